"""The one way a benchmark script saves its result: ``benchmarks/results/<name>.json``, read by ``render.py`` into
BENCHMARKS.md.

A result holds its provenance (commit, UTC date, machine = CPU model and cores, 1-minute load average at the start
and at the end, the exact command line, wall time), the script's tables (columns, per-column format specs and rows
of raw values) and the named values its section's prose quotes:

    rec = Record("bench_model", args.out)          # the clock and the load start here
    t = rec.table("sweep", "Fig. 2 sweep", [("jobs", "d"), ("wall s", ".2f")])
    t.add(2, 8.64)                                   # prints the markdown row at once (the header first)
    rec.values(sweep_wall_s=8.64)
    rec.save()                                       # -> <out>/bench_model.json

The console shows each table as the page will, row by row as it is measured.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"  # the committed results, which render.py makes BENCHMARKS.md from
QUICK_ENV = "AEOLIAN_BENCH_RESULTS"  # run_all.py --quick points the scripts' default output here, away from RESULTS


def results_dir() -> Path:
    """Where a script writes its result by default: RESULTS, or the folder named by $AEOLIAN_BENCH_RESULTS."""
    return Path(os.environ.get(QUICK_ENV) or RESULTS)


def cpu_model() -> str:
    """lscpu's model name ('?' where lscpu is missing)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "?"
    return next((line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name:")), "?")


def machine() -> str:
    return f"{cpu_model()}, {os.cpu_count()} cores"


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"


def utc_now() -> str:
    return f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC"


def command_line() -> str:
    """The command as run, with paths inside the project written relative to its root."""
    root = str(HERE.parent) + os.sep
    return shlex.join(a.removeprefix(root) for a in [sys.executable, *sys.argv])


def cell(value, spec: str = "") -> str:
    """One table cell: None (NaN is stored as None) is '-', a number takes the column's format spec."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, spec) if spec and isinstance(value, (int, float)) else str(value)


def markdown(table: dict) -> str:
    """A stored table as markdown (what render.py writes and Table.add prints)."""
    formats = table.get("formats") or [""] * len(table["columns"])
    lines = ["| " + " | ".join(table["columns"]) + " |", "|---" * len(table["columns"]) + "|"]
    lines += ["| " + " | ".join(cell(v, f) for v, f in zip(row, formats)) + " |" for row in table["rows"]]
    return "\n".join(lines)


def _plain(x):
    """JSON-safe: NaN and inf become None, numpy scalars Python numbers."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


class Table:
    def __init__(self, title: str, columns: list[tuple[str, str]], echo: bool):
        self.data = {"title": title, "columns": [c for c, _ in columns], "formats": [f for _, f in columns],
                     "rows": []}
        self.echo = echo

    def add(self, *cells) -> None:
        if len(cells) != len(self.data["columns"]):
            raise ValueError(f"{len(cells)} cells for the columns {self.data['columns']}")
        if self.echo:
            text = markdown({**self.data, "rows": [cells]})
            print(("\n" + (f"{self.data['title']}\n" if self.data["title"] else "") + text) if not self.data["rows"]
                  else text.splitlines()[-1], flush=True)
        self.data["rows"].append(list(cells))


class Record:
    def __init__(self, name: str, out: str | Path | None = None, echo: bool = True):
        self.name, self.out, self.echo = name, Path(out) if out else results_dir(), echo
        self._t0 = time.monotonic()
        self.provenance = {"commit": commit(), "date": utc_now(), "machine": machine(),
                           "load_start": os.getloadavg()[0], "command": command_line()}
        self.tables: dict[str, Table] = {}
        self._values: dict = {}

    def table(self, name: str, title: str, columns: list[tuple[str, str]]) -> Table:
        """A new table: columns are (header, format spec of its numbers, '' for as is)."""
        self.tables[name] = Table(title, columns, self.echo)
        return self.tables[name]

    def frame(self, name: str, title: str, df, spec: str = ".4g") -> Table:
        """A pandas DataFrame as a table, its floats in `spec`."""
        table = self.table(name, title, [(str(c), spec if df[c].dtype.kind == "f" else "") for c in df.columns])
        for row in df.itertuples(index=False):
            table.add(*row)
        return table

    def values(self, **named) -> None:
        self._values.update(named)

    def save(self) -> Path:
        prov = {**self.provenance, "load_end": os.getloadavg()[0],
                "wall_seconds": round(time.monotonic() - self._t0, 1)}
        data = {"script": self.name, "provenance": prov, "tables": {k: t.data for k, t in self.tables.items()},
                "values": self._values}
        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / f"{self.name}.json"
        path.write_text(json.dumps(_plain(data), indent=1) + "\n")
        print(f"wrote {path}")
        return path


def add_out_option(parser, flag: str = "--out") -> None:
    """The results directory option of every script (tests write elsewhere)."""
    parser.add_argument(flag, default=str(results_dir()), help=f"directory of the result JSON (default {results_dir()})")


def main(argv=None) -> int:
    """Time a command that is not a benchmark script (CI, make run) and save its wall time as result NAME."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__, usage="record.py NAME [--out DIR] -- CMD ...")
    ap.add_argument("name", help="result name, e.g. ci or make_run")
    add_out_option(ap)
    argv = sys.argv[1:] if argv is None else argv
    if "--" not in argv:
        ap.error("give the command after --")
    a, cmd = ap.parse_args(argv[:argv.index("--")]), argv[argv.index("--") + 1:]
    rec = Record(a.name, a.out)
    rec.provenance["command"] = shlex.join(cmd)
    rc = subprocess.run(cmd).returncode
    rec.values(exit_code=rc)  # the wall time is the provenance's
    rec.save()
    return rc


if __name__ == "__main__":
    sys.exit(main())
