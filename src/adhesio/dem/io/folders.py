"""The output-folder guard of runs.

:func:`check_output_folder` / :func:`open_output_folder`: refuse a folder holding another run
(or anything else) before any file is touched, then clear it (``overwrite``) or remove the temp
files of killed writes (:func:`remove_stale_temp_files`).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path


from ...errors import ParameterError
from .atomic import atomic_write_text


#: temp files of atomic writes (a killed write leaves one behind)
TMP_GLOBS = ("checkpoint_*.h5.*.tmp", "failure_*.h5.*.tmp", "*.pvd.*.tmp", "energy.csv.*.tmp",
             "*.vtu.*.tmp", "*.h5.*.tmp", "*.csv.*.tmp", "*.json.*.tmp", "*.toml.*.tmp",
             "*.png.*.tmp")
#: marker file of a run folder: what wrote it, for which scenario (JSON)
RUN_MARKER = "adhesio-run.json"


def folder_identity(folder) -> str | None:
    """The identity (scenario digest) recorded in a run folder, or None (no marker)."""
    try:
        return json.loads((Path(folder) / RUN_MARKER).read_text()).get("identity")
    except (OSError, ValueError, AttributeError):
        return None


def check_output_folder(folder, identity: str, resume: bool = False, overwrite: bool = False,
                        key: str = "--out", kind: str = "run",
                        legacy_identity=None) -> str:
    """Decide what may happen to an output folder, touching nothing: "new" (absent or empty),
    "resume" (it holds a run of the same ``identity`` and ``resume``), "overwrite" (it holds an
    adhesio run and ``overwrite``).  Otherwise ParameterError naming the folder: a folder of
    another run without ``overwrite``, of the same run without ``resume`` or ``overwrite``, or a
    folder that holds no adhesio run (never cleared: ``overwrite`` removes run folders only).
    ``legacy_identity(folder)`` may supply the identity of folders written before the marker."""
    folder = Path(folder)
    if resume and overwrite:
        raise ParameterError("--overwrite", True, "not together with --resume")
    if folder.exists() and not folder.is_dir():
        raise ParameterError(key, str(folder), "a folder (this is a file)")
    entries = list(folder.iterdir()) if folder.is_dir() else []
    if not entries:
        if resume:
            raise ParameterError("--resume", str(folder), f"a folder holding a {kind} to continue",
                                 "it is empty or absent")
        return "new"
    have = folder_identity(folder)
    if have is None and legacy_identity is not None:
        have = legacy_identity(folder)
    if have is None:
        raise ParameterError(key, str(folder), f"a new or empty folder, or one holding an adhesio {kind}",
                             "it holds other files; nothing was changed")
    if overwrite:
        return "overwrite"
    if have != identity and resume:
        raise ParameterError("--resume", str(folder), f"a folder holding a {kind} of this set-up",
                             "the scenario file changed since it was started; nothing was changed")
    if have != identity:
        raise ParameterError(key, str(folder), "a new or empty folder, or --overwrite",
                             f"it holds a {kind} of a different set-up; nothing was changed")
    if not resume:
        raise ParameterError(key, str(folder), "a new or empty folder, --resume or --overwrite",
                             f"it holds this {kind} already; nothing was changed")
    return "resume"


def check_results_folder(folder, resume: bool = False, key: str = "--out") -> None:
    """The folder guard of ``adhesio test`` runs (touching nothing): a new or empty folder, or
    ``resume`` into a folder holding results; a file, or a non-empty folder without
    ``resume``, is refused naming it.  Their checkpoints are verified by
    :func:`read_checkpoint` like every other."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(key, str(folder), "a folder (this is a file)")
    if folder.is_dir() and any(folder.iterdir()) and not resume:
        raise ParameterError(key, str(folder), "a new or empty folder (or pass --resume)",
                             "it holds files; nothing was changed")


def open_output_folder(folder, decision: str, identity: str, info: dict | None = None) -> list[Path]:
    """Act on :func:`check_output_folder`'s decision (after all other validation): clear the
    folder for "overwrite" (its contents as a whole), create it, remove the temp files of
    killed writes, record the marker.  Returns the temp files removed."""
    folder = Path(folder)
    if decision == "overwrite":
        for p in list(folder.iterdir()):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    folder.mkdir(parents=True, exist_ok=True)
    removed = remove_stale_temp_files(folder)
    if decision != "resume" or not (folder / RUN_MARKER).exists():
        atomic_write_text(folder / RUN_MARKER, json.dumps({"identity": identity, **(info or {})}, indent=1))
    return removed


def remove_stale_temp_files(folder) -> list[Path]:
    """Remove the temp files that killed atomic writes left in ``folder`` (and one level of
    sub-folders, e.g. vtk/, checkpoints/)."""
    folder = Path(folder)
    removed = []
    for d in [folder, *(p for p in folder.iterdir() if p.is_dir())]:
        for pat in TMP_GLOBS:
            for p in d.glob(pat):
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed
