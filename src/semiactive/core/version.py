"""The installed package's version (from its metadata), used by result folders and resume checks."""

from importlib.metadata import PackageNotFoundError, version


def _installed_version() -> str:
    try:
        return version("semiactive")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0.0.0+src"


__version__ = _installed_version()
