"""Where the package's data lives: the source tree (editable install) or the ament share dir."""

from pathlib import Path

PACKAGE = 'neony_ros'
_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def share_file(*parts: str) -> Path:
    """Return a file installed under ``share/neony_ros`` (or the same path in the source tree).

    Raises FileNotFoundError with a sentence naming both places looked in.
    """
    candidates = [_SOURCE_ROOT.joinpath(*parts)]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)).joinpath(*parts))
    except Exception:  # not in an ament index (a plain venv install): the source tree only
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"{'/'.join(parts)} not found in {', '.join(str(c) for c in candidates)}.")


def default_params_file() -> Path:
    """Return the shipped ``config/neony.yaml``."""
    return share_file('config', 'neony.yaml')
