"""Empty a DEM run directory that holds a run of another scene, engine or LAMMPS pair form (the base scene or a sweep
row changed, or the run is from before LAMMPS' transport decks took pair granular), or
a finished run whose outputs Snakemake removed to redo it.

    python workflow/scripts/clear_stale_run.py SCENE.yaml ENGINE RUN_DIR

`aeolian dem run` refuses to mix scenes in one directory, and resumes an interrupted run of the same scene from its
restart files; this keeps the second behaviour and makes a changed scene start afresh, as Snakemake expects.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from aeolian.dem.runner import run_identity
from aeolian.scene import Scene


def main(scene_file: str, engine: str, rundir: str) -> int:
    meta = Path(rundir) / "run.json"
    if not meta.exists():
        return 0
    if (Path(rundir) / "DONE").exists() and not (Path(rundir) / "summary.json").exists():
        shutil.rmtree(rundir)  # Snakemake removed the outputs of a finished run to redo it (e.g. its bed changed)
        print(f"{rundir}: finished run asked to be redone; removed")
        return 0
    mine = run_identity(Scene.load(scene_file), engine)  # the CLI's default LAMMPS pair form, as the rule runs it
    if json.loads(meta.read_text()) != mine:
        shutil.rmtree(rundir)
        print(f"{rundir}: held a run of another scene, engine or LAMMPS pair form; removed")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
