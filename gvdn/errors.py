"""The package's exceptions: one flat hierarchy, one-line messages (Gymnasium's `error.py` style).

Every error a user can cause (bad files, unknown names, bad configuration) is a `GvdnError`;
the CLI turns it into a one-line message and exit status 2.
"""

from __future__ import annotations


class GvdnError(Exception):
    """Base class of every error this package raises on bad input."""


class DataError(GvdnError):
    """A data file is missing, malformed or inconsistent."""


class ChecksumError(DataError):
    """A data file's sha256 differs from the manifest."""


class DownloadError(DataError):
    """A file could not be downloaded."""


class UnknownHouseError(GvdnError, KeyError):
    """The house name or scan id is not known."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class UnknownViewpointError(GvdnError, KeyError):
    """A viewpoint id is not in the house."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ConfigError(GvdnError, ValueError):
    """A configuration value or command-line option is invalid."""


class DependencyNotInstalled(GvdnError):
    """An optional dependency (an extra of the package) is not installed."""
