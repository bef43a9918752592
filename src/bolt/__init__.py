"""Bolt: clothing virtual characters at scale."""

__version__ = "0.1.0"
