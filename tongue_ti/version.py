"""The package version (one place; tongue_ti.__version__ re-exports it)."""
__version__ = "0.1.0"
