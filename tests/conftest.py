"""Shared fixtures. Importing trackctl enables float64 before any test builds an array."""

import trackctl  # noqa: F401
