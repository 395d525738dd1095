"""The version of ftrobot (read by hatch for the package metadata)."""

__version__ = "0.1.0"
