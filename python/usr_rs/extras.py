"""Optional dependencies: the one error a missing extra raises (the CLI reports it as a usage error,
exit 2, with the install command)."""

from __future__ import annotations


class MissingExtra(ImportError):
    """An optional dependency of usr_rs is not installed; the message names the extra to install."""


def missing(feature: str, module: str, extra: str) -> MissingExtra:
    """The error for ``feature`` needing ``module`` from the extra ``extra``."""
    return MissingExtra(f"{feature} needs {module}, an optional extra: pip install 'usr_rs[{extra}]'")
