"""bsn's version, at the bottom of the layers so that anything may record it."""

__version__ = "0.1.0"
