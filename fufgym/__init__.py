"""fufgym: a Gymnasium environment for crawling gaits of a flexible undulatory fin robot."""

__version__ = "0.1.0"
