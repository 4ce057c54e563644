"""Output folders that never overwrite a user's data.

A folder made by the workbench carries a marker file; the workbench writes again into a folder
only if it is new, empty, or carries its marker (or ``force=True``). It never writes into a
measurement campaign folder.
"""

from __future__ import annotations

from pathlib import Path

MARKER = ".scara-output"


class OutputFolderError(ValueError):
    """Raised when an output folder may not be written to."""


def prepare_output_dir(path, force: bool = False, forbidden: tuple = (), purpose: str = "output") -> Path:
    """Create (or reuse) ``path`` as a workbench output folder and return it.

    Parameters
    ----------
    path : str or Path
        The folder to write into.
    force : bool
        Allow writing into an existing non-empty folder that the workbench did not make.
    forbidden : tuple of paths
        Folders that must never be written into, nor any folder inside them (e.g. the campaign).
    """
    out = Path(path).expanduser().resolve()
    for f in forbidden:
        f = Path(f).expanduser().resolve()
        if out == f or f in out.parents:
            raise OutputFolderError(f"--out {str(out)!r} is inside {str(f)!r}; refusing to write there")
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"--out {str(out)!r} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).exists() and not force:
        raise OutputFolderError(
            f"--out {str(out)!r} already holds files the workbench did not write; choose another folder or pass --force"
        )
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text(f"written by the SCARA workbench ({purpose}); safe to delete\n")
    return out


def safe_child(out_dir: Path, name: str) -> Path:
    """Return ``out_dir / name`` after checking it stays inside ``out_dir``."""
    p = (Path(out_dir) / name).resolve()
    if Path(out_dir).resolve() not in p.parents:
        raise OutputFolderError(f"{name!r} would be written outside {str(out_dir)!r}")
    p.parent.mkdir(parents=True, exist_ok=True)
    return p
