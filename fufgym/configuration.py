"""The configuration system: typed frozen sections, one loader, one error format, YAML files.

Every configuration of the project is a tree of *sections*, frozen dataclasses declared with
`@section`: the envs' EnvConfig (fufgym.envs.config), the agents' AgentConfig (agents.config) and
the ground experiments' CrawlConfig (fufgym.experiments.contact). A section is validated from its
type annotations and Field constraints whenever an instance is made: from a YAML file, a mapping,
the command line, or Python (dataclasses.replace included). Each field carries its help text
(`Field(description=...)`), the one source of the command-line help and the docs of the field.

    load(cls, overrides, base)   the one loader: nested overrides (the YAML format) over `base`
                                 (default cls()); sections merge key by key, a section with
                                 presets also takes a preset name or {preset: NAME, key: value}
    read_mapping(path, error)    a YAML file's mapping; syntax errors name the file, line, column
    leaves(cls)                  every leaf field: dotted name, default, help, allowed values
    plain(config)                a YAML-serialisable nested dict

Errors: an unknown key or an invalid value raises ConfigError (or the section family's subclass,
e.g. agents.config.AgentConfigError) naming the dotted key and the allowed keys or values:

    unknown key reward.energy_wieght; allowed keys of reward: thrust_weight, ...; did you mean energy_weight?
    fidelity.newton = 'quasi' is invalid; allowed values: 'full', 'modified', 'per-step'

Validation is pydantic's (pydantic.dataclasses): it turns the annotations into checks and
conversions (nested sections, optional values, unions, tuples, literals, bounds), keeps the
dataclass interface (frozen instances, dataclasses.fields/replace, pickling, equality) and
reports where an error is (its path in the tree), which `explain` turns into the messages above.
Numbers are finite (no NaN or Inf), never booleans; a YAML string that reads as a number (YAML
reads 1e-3, without a dot, as a string) is taken as that number.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping

import annotated_types
from pydantic import AfterValidator, BeforeValidator, ConfigDict, ValidationError
from pydantic.dataclasses import dataclass as _pydantic_dataclass


class ConfigError(ValueError):
    """An unknown key or an invalid value in a configuration."""


class FieldError(ValueError):
    """Raised by a section's __post_init__ for a value that depends on other fields.

    Args:
        field: the field's name in the section (dotted for a field of a sub-section).
        value: the invalid value.
        allowed: the allowed values, e.g. "a length below width = 0.1".
    """

    def __init__(self, field: str, value, allowed: str):
        super().__init__(f"{field} = {value!r} is invalid; allowed values: {allowed}")
        self.field, self.value, self.allowed = field, value, allowed


class Allowed:
    """Annotated metadata: the allowed values of a type in words, for errors and help, where the
    type alone does not say it (e.g. Annotated[tuple[int, ...], Allowed("a list of signs")])."""

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return f"Allowed({self.text!r})"


class RelativeToFile:
    """Annotated metadata of a path field: a relative path written in a config file is relative to
    that file's folder (given in Python or on the command line: to the working directory)."""


# ---- value types --------------------------------------------------------------------------------
def refuse_bool(value):
    """A BeforeValidator: refuse true/false where a number is meant (bool is an int in Python)."""
    if isinstance(value, bool):
        raise ValueError("true/false is not a number")
    return value


Number = Annotated[float, BeforeValidator(refuse_bool)]
"""A finite float; an int, or a string that reads as a number, is converted; a bool is refused."""
Integer = Annotated[int, BeforeValidator(refuse_bool)]
"""An int; a float with no fractional part is converted; a bool is refused."""


def number(**bounds) -> Any:
    """Number with bounds (gt, ge, lt, le), for the items of tuples: number(ge=0)."""
    return Annotated[(float, BeforeValidator(refuse_bool), *(_BOUNDS[k](v) for k, v in bounds.items()))]


_BOUNDS = {"gt": annotated_types.Gt, "ge": annotated_types.Ge, "lt": annotated_types.Lt, "le": annotated_types.Le}


def _ordered(pair):
    if pair[0] > pair[1]:
        raise ValueError("low > high")
    return pair


def Range(**bounds) -> Any:  # noqa: N802  (a type factory, used like a type)
    """A pair (low, high) of numbers within bounds (gt, ge, lt, le) with low <= high."""
    item = number(**bounds)
    return Annotated[tuple[item, item], AfterValidator(_ordered), Allowed(f"a pair [low, high] of {describe(item, plural=True)} with low <= high")]


def _as_list(value):
    return [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def ListOf(item, non_empty: bool = True) -> Any:  # noqa: N802  (a type factory, used like a type)
    """A tuple of items from a YAML list (a single number counts as a list of one)."""
    extra = (annotated_types.MinLen(1),) if non_empty else ()
    return Annotated[(tuple[item, ...], BeforeValidator(_as_list), *extra)]


# ---- sections -----------------------------------------------------------------------------------
_PYDANTIC_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False, revalidate_instances="never")


def section(name: str, error: type[ConfigError] = ConfigError):
    """Class decorator: a frozen, validated config section.

    Args:
        name: the section's dotted place in its tree ("fidelity", "ppo.policy_kwargs"; "" for a
            root): the prefix of its error messages when it is made directly.
        error: the ConfigError subclass its errors raise (and, for a root, every error of a
            load over it).
    """

    def make(cls):
        made = _pydantic_dataclass(frozen=True, config=_PYDANTIC_CONFIG)(cls)
        made.__section__ = name
        made.__config_error__ = error
        made.__presets__ = None
        made.__preset_items__ = ""
        validated_init = made.__init__

        @functools.wraps(validated_init)
        def __init__(self, *args, **kwargs):
            names = [f.name for f in dataclasses.fields(made)]
            if len(args) > len(names):
                raise TypeError(f"{made.__name__} takes at most {len(names)} positional arguments ({len(args)} given)")
            given = dict(zip(names, args), **kwargs)  # by name: errors locate fields by name
            try:
                validated_init(self, **given)
            except ValidationError as exc:
                raise error(explain(exc, made, given, name)) from None

        made.__init__ = __init__
        return made

    return make


def is_section(tp) -> bool:
    return isinstance(tp, type) and hasattr(tp, "__section__") and hasattr(tp, "__pydantic_fields__")


def register_presets(cls, presets: Mapping[str, Any], items: str) -> None:
    """Named instances of a section (which must have a `name` field): where the section is a
    field, a preset name stands for its instance and {preset: NAME, key: value, ...} for values
    over it; `items` names what such a mapping holds ("knobs", "scene values")."""
    cls.__presets__ = presets
    cls.__preset_items__ = items


def fields_of(cls) -> dict:
    """{name: pydantic FieldInfo} of a section, in declaration order."""
    return cls.__pydantic_fields__


def _strip(tp):
    """(type, metadata) with Annotated layers removed and their metadata collected."""
    metadata: list = []
    while typing.get_origin(tp) is Annotated:
        metadata = list(tp.__metadata__) + metadata
        tp = typing.get_args(tp)[0]
    return tp, metadata


def _optional(tp):
    """(inner type, True) for X | None, else (tp, False)."""
    tp, _ = _strip(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if type(None) in args:
            rest = [a for a in args if a is not type(None)]
            if len(rest) == 1:
                return rest[0], True
    return tp, False


def _section_type(tp):
    """The section class of a field annotated with a section (or an optional one), else None."""
    inner, _ = _optional(tp)
    inner, _ = _strip(inner)
    return inner if is_section(inner) else None


def _is_mapping_type(tp) -> bool:
    tp, _ = _strip(tp)
    return tp is dict or typing.get_origin(tp) is dict


# ---- loading ------------------------------------------------------------------------------------
def load(cls, overrides: Mapping | Any = None, base=None, source: str | Path | None = None):
    """An instance of section `cls`: `overrides` applied over `base` (default cls()).

    overrides: a nested mapping in the YAML files' format (or an instance of cls, returned as it
    is). A sub-section's mapping is applied over the base's sub-section (over its defaults where
    the base has None); an instance replaces it; None sets an optional one to None. A sub-section
    with presets (register_presets) also takes a preset name, or {preset: NAME, ...} for values
    over that preset; a mapping that changes a value is named "custom" unless it sets `name`. A
    mapping-typed field (e.g. an agent config's env overrides) is merged key by key, anything else
    is replaced. `source` (a file) prefixes the error messages.
    """
    error = cls.__config_error__
    try:
        if overrides is None:
            overrides = {}
        start = base if base is not None else cls()
        return _apply(cls, start, overrides, (), error)
    except ConfigError as exc:
        if source is not None:
            raise type(exc)(f"{source}: {exc}") from None
        raise


def _dotted(path) -> str:
    return ".".join(path)


def _apply(cls, base, overrides, path: tuple, error):
    if isinstance(overrides, cls):
        return overrides
    if not isinstance(overrides, Mapping):
        where = _dotted(path) or "a config"
        raise error(f"{where} = {overrides!r} is invalid; allowed values: {describe(cls)}")
    fields = fields_of(cls)
    changes = {}
    for key, value in overrides.items():
        if key not in fields:
            raise error(unknown_key(cls, path, key))
        current = None if base is None else getattr(base, key)
        kind = _section_type(fields[key].annotation)
        if kind is not None:
            changes[key] = _resolve(kind, value, current, path + (key,), error)
        elif _is_mapping_type(fields[key].annotation) and isinstance(value, Mapping) and isinstance(current, Mapping):
            changes[key] = merge(current, value)
        else:
            changes[key] = value
    # Without a base (a section with required fields, made afresh) the validator fills in the defaults.
    values = {} if base is None else {f.name: getattr(base, f.name) for f in dataclasses.fields(cls)}
    values.update(changes)
    try:
        return cls.__pydantic_validator__.validate_python(values)
    except ValidationError as exc:
        raise error(explain(exc, cls, values, _dotted(path))) from None


def _resolve(kind, value, current, path: tuple, error):
    """The sub-section `kind` at `path` from an override value over the current instance."""
    if value is None or isinstance(value, kind):
        return value  # None is validated by the parent (an optional section, or an error)
    presets = kind.__presets__
    if presets is not None and isinstance(value, str):
        if value not in presets:
            raise error(f"{_dotted(path)} = {value!r} is invalid; allowed values: {describe(kind)}")
        return presets[value]
    if not isinstance(value, Mapping):
        return value  # validated by the parent, which names the allowed values
    data = dict(value)
    if presets is not None and "preset" in data:
        name = data.pop("preset")
        if not isinstance(name, str) or name not in presets:
            raise error(f"{_dotted(path)}.preset = {name!r} is invalid; allowed values: {', '.join(map(repr, presets))}")
        start = presets[name]
    else:
        start = current if current is not None else _defaults_or_none(kind)
    made = _apply(kind, start, data, path, error)
    if presets is not None and "name" not in data and _differs(made, start):
        made = dataclasses.replace(made, name="custom")
    return made


def _defaults_or_none(kind):
    """kind() when every field has a default, else None (the override must give the rest)."""
    try:
        return kind()
    except ConfigError:
        return None


def resolve_section(kind, value, base=None, path: tuple | None = None):
    """An instance of section `kind` from a preset name, an instance, or a mapping of values (over
    a preset with `preset: NAME`, else over `base`, default kind()), as a field of that section
    type resolves it in `load`."""
    path = path if path is not None else tuple(p for p in (kind.__section__,) if p)
    made = _resolve(kind, value, base, path, kind.__config_error__)
    if not isinstance(made, kind):
        raise kind.__config_error__(f"{_dotted(path)} = {value!r} is invalid; allowed values: {describe(kind)}")
    return made


def _differs(a, b) -> bool:
    return any(getattr(a, f.name) != getattr(b, f.name) for f in dataclasses.fields(a) if f.name != "name")


def merge(a: Mapping, b: Mapping) -> dict:
    """Deep merge of b over a (mappings key by key, everything else replaced)."""
    out = dict(a)
    for k, v in b.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


def unflatten(pairs: Mapping[str, Any], error: type[ConfigError] = ConfigError) -> dict:
    """{"ppo.learning_rate": 1e-4} -> {"ppo": {"learning_rate": 1e-4}}."""
    out: dict = {}
    for dotted, value in pairs.items():
        node = out
        parts = dotted.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise error(f"override {dotted} conflicts with another override of {p}")
        node[parts[-1]] = value
    return out


# ---- errors -------------------------------------------------------------------------------------
def unknown_key(cls, path: tuple, key) -> str:
    """'unknown key PATH.KEY; allowed keys of PATH: ...; did you mean ...?'"""
    names = list(fields_of(cls))
    if cls.__presets__ is not None:
        names = ["preset"] + names
    where = _dotted(path)
    full = f"{where}.{key}" if where else str(key)
    text = f"unknown key {full}; allowed keys{f' of {where}' if where else ''}: {', '.join(names)}"
    close = difflib.get_close_matches(str(key), names, n=1)
    return text + (f"; did you mean {close[0]}?" if close else "")


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


def _lookup(data, names):
    for n in names:
        if isinstance(data, Mapping):
            data = data.get(n, _MISSING)
        elif dataclasses.is_dataclass(data):
            data = getattr(data, n, _MISSING)
        else:
            return _MISSING
    return data


def explain(exc: ValidationError, cls, data, prefix: str = "") -> str:
    """The message of a pydantic ValidationError raised validating `data` into section `cls`
    (whose place in its tree is `prefix`): the first error, as the dotted key with its value and
    the allowed values, or as an unknown key with the allowed keys."""
    err = exc.errors(include_url=False)[0]
    loc = err["loc"]
    owner, names = cls, []
    field = None
    consumed = 0
    for i, el in enumerate(loc):
        if owner is None or not isinstance(el, str):
            break
        if el not in fields_of(owner):
            if err["type"] in ("unexpected_keyword_argument", "extra_forbidden") and i == len(loc) - 1:
                return unknown_key(owner, tuple(p for p in (prefix,) if p) + tuple(names), el)
            break
        field = (owner, el)
        names.append(el)
        consumed = i + 1
        owner = _section_type(fields_of(owner)[el].annotation)
    path = ".".join([p for p in (prefix,) if p] + names)
    error = (err.get("ctx") or {}).get("error")
    if err["type"] == "value_error" and isinstance(error, FieldError):
        where = f"{path}.{error.field}" if path else error.field
        return f"{where} = {error.value!r} is invalid; allowed values: {error.allowed}"
    if field is None:
        return f"{prefix or cls.__name__}: {err['msg']}"
    info = fields_of(field[0])[field[1]]
    allowed = describe(info.annotation, info.metadata)
    if err["type"] in ("missing", "missing_argument") and consumed == len(loc):
        return f"{path} is required; allowed values: {allowed}"
    value = _lookup(data, names)
    return f"{path} = {value!r} is invalid; allowed values: {allowed}"


# ---- describing types ---------------------------------------------------------------------------
def _bounds(metadata) -> str:
    words = []
    for m in metadata:
        for attr, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            v = getattr(m, attr, None)
            if isinstance(m, (annotated_types.Gt, annotated_types.Ge, annotated_types.Lt, annotated_types.Le, annotated_types.Interval)) and v is not None:
                words.append(f"{op} {v:g}")
    return " and ".join(words)


def _show(value) -> str:
    if value is True or value is False:
        return "true" if value else "false"
    return repr(value)


def describe(tp, metadata=(), plural: bool = False) -> str:
    """The allowed values of a type in words, e.g. "a finite number > 0", "'fast', 'balanced' or a
    mapping of knobs", "null or a pair [low, high] of finite numbers >= 0 with low <= high"."""
    tp, inner = _strip(tp)
    metadata = list(inner) + list(metadata)
    for m in metadata:
        if isinstance(m, Allowed):
            return m.text
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        # Bounds given on an optional field (Field(gt=0) on X | None) are the value's.
        inherited = [m for m in metadata if isinstance(m, (annotated_types.Gt, annotated_types.Ge, annotated_types.Lt, annotated_types.Le, annotated_types.Interval))]
        options = [describe(a, inherited, plural=plural) for a in args if a is not type(None)]
        text = " or ".join(options)
        return f"null or {text}" if type(None) in args else text
    if origin is Literal:
        return ", ".join(_show(a) for a in args)
    if tp is bool:
        return "true, false"
    if tp in (int, float):
        kind = ("integers" if plural else "an integer") if tp is int else ("finite numbers" if plural else "a finite number")
        rule = _bounds(metadata)
        return f"{kind} {rule}" if rule else kind
    if tp is str:
        return "strings" if plural else "a string"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            non_empty = any(isinstance(m, annotated_types.MinLen) and m.min_length >= 1 for m in metadata)
            return f"a {'non-empty ' if non_empty else ''}list of {describe(args[0], plural=True)}"
        return f"a list of {len(args)} values ({', '.join(describe(a) for a in args)})"
    if is_section(tp):
        what = f"a mapping of {tp.__preset_items__ or (tp.__section__ + ' keys')}"
        if tp.__presets__ is not None:
            return f"{', '.join(map(repr, tp.__presets__))} or {what}"
        return what
    if tp is dict or origin is dict:
        return "a mapping"
    return getattr(tp, "__name__", str(tp))


# ---- command-line leaves ------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Leaf:
    """One leaf field of a section tree, as a command-line option --NAME VALUE.

    Attributes:
        name: dotted name ("ppo.policy_kwargs.log_std_init"); default: its default value.
        help: the field's description (complete sentences); allowed: its allowed values in words.
        is_list: the value is a list (one option value per item); is_text: the value is taken as
            the text given (no YAML reading); optional: null is allowed.
    """

    name: str
    default: Any
    help: str
    allowed: str
    is_list: bool
    is_text: bool
    optional: bool


def leaves(cls, prefix: str = "") -> list[Leaf]:
    """Every leaf field of section `cls`, depth first (a sub-section is not a leaf, its fields
    are; mapping-typed fields such as an agent config's env overrides are left out)."""
    out = []
    defaults = cls()
    for name, info in fields_of(cls).items():
        kind = _section_type(info.annotation)
        inner, optional = _optional(info.annotation)
        if kind is not None and not optional:
            out.extend(leaves(kind, f"{prefix}{name}."))
            continue
        if _is_mapping_type(info.annotation):
            continue
        bare, _ = _strip(inner)
        is_list = typing.get_origin(bare) is tuple
        is_text = bare is str or (typing.get_origin(bare) is Literal and all(isinstance(a, str) for a in typing.get_args(bare)))
        out.append(Leaf(prefix + name, getattr(defaults, name), info.description or "", describe(info.annotation, info.metadata), is_list, is_text, optional))
    return out


def read_value(text: str, leaf: Leaf | None = None):
    """A command-line value: read as YAML ("1e-4", "[64, 64]", "null", "true", "{start: 3e-4}"),
    except for a text leaf (taken as given); "null", "none" and "~" are None for an optional leaf."""
    if leaf is not None and leaf.optional and text.strip().lower() in ("null", "none", "~"):
        return None
    if leaf is not None and leaf.is_text:
        return text
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


# ---- plain data ---------------------------------------------------------------------------------
def plain(x):
    """Nested dicts, lists and scalars (YAML-serialisable) of a config: sections become mappings,
    tuples lists."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        # A section's __omit_when_null__ fields appear only when set: an optional extension of a
        # section leaves the plain form, and so the cache fingerprints made from it, of every
        # config that does not use it unchanged.
        omit = getattr(type(x), "__omit_when_null__", ())
        return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x) if not (f.name in omit and getattr(x, f.name) is None)}
    if isinstance(x, (tuple, list)):
        return [plain(v) for v in x]
    if isinstance(x, Mapping):
        return {k: plain(v) for k, v in x.items()}
    return x


# ---- files --------------------------------------------------------------------------------------
def read_mapping(path: str | Path, error: type[Exception] = ConfigError) -> dict:
    """The mapping in a YAML file (an empty file is an empty mapping).

    Raises `error` for a file that cannot be read, that is not valid YAML (the message names the
    file, the line and the column, 1-based), or whose top level is not a mapping.
    """
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise error(f"cannot read config file {str(path)!r}: {exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"config file {str(path)!r} is not valid YAML: {_describe_yaml_error(exc)}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise error(f"config file {str(path)!r} must hold a mapping of keys to values")
    return data


def _describe_yaml_error(exc) -> str:
    """'line L, column C: problem (context at line L2, column C2)' for a marked YAML error."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    if mark is None:
        return problem
    text = f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    context, context_mark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    if context and context_mark is not None:
        text += f" ({context} at line {context_mark.line + 1}, column {context_mark.column + 1})"
    return text


def resolve_relative(value, config_file: str | Path):
    """`value` (a path string) made absolute against the folder of `config_file` if it is
    relative; None and absolute paths are returned unchanged."""
    if value is None or not isinstance(value, (str, Path)):
        return value
    path = Path(value).expanduser()
    if path.is_absolute():
        return str(path)
    return str((Path(config_file).resolve().parent / path).resolve())


def read_config(cls, path: str | Path) -> dict:
    """The overrides in a config file of section `cls`: its mapping, with the relative paths of
    RelativeToFile fields resolved against the file's folder."""
    data = read_mapping(path, cls.__config_error__)
    return _resolve_paths(cls, data, path)


def _resolve_paths(cls, data: dict, path) -> dict:
    out = dict(data)
    fields = fields_of(cls)
    for key, value in data.items():
        if key not in fields:
            continue  # reported by load
        info = fields[key]
        kind = _section_type(info.annotation)
        if kind is not None and isinstance(value, Mapping):
            out[key] = _resolve_paths(kind, dict(value), path)
        elif any(isinstance(m, RelativeToFile) for m in list(info.metadata) + _strip(_optional(info.annotation)[0])[1]):
            out[key] = resolve_relative(value, path)
    return out


def load_file(cls, path: str | Path, base=None):
    """An instance of section `cls` from the overrides in a YAML file (over `base`); errors name
    the file."""
    return load(cls, read_config(cls, path), base, source=path)
