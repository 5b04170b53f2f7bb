"""`python -m fufgym` runs the command-line interface."""

from fufgym.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
