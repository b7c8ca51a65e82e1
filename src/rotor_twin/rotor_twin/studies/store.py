"""The results of a study on disk: Parquet part files written as cases finish.

``OUT/`` holds ``study.json`` (the study's fingerprint and size) and ``part-NNNNNN.parquet``
files, each a batch of finished rows, written to a temporary name and renamed (a kill never
leaves half a part). On resume the cases in the parts are skipped; :func:`read_table` joins the
parts into one table sorted by case, one row per case (a case in two parts — a kill between
writing a part and recording it cannot cause that, but a crash of the file system might —
keeps its first row).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from rotor_twin.errors import UserError


class StudyStore:
    """Appends result rows to a study folder and tells which cases are done."""

    def __init__(self, folder: str | Path, fingerprint: str, n_cases: int, columns: list[str],
                 *, fresh: bool = False, text_columns: tuple[str, ...] = ()):
        self.folder = Path(folder)
        self.columns = columns
        self.text_columns = tuple(text_columns)
        meta = self.folder / "study.json"
        if self.folder.exists() and not self.folder.is_dir():
            raise UserError(f"results {self.folder}: exists and is not a folder")
        if meta.is_file() and not fresh:
            old = json.loads(meta.read_text())
            if old.get("fingerprint") != fingerprint:
                raise UserError(
                    f"results {self.folder}: holds another study (fingerprint "
                    f"{old.get('fingerprint')}, this one {fingerprint}); give another --out "
                    f"or --fresh to start over")
        elif fresh and self.folder.exists():
            for p in self.folder.glob("part-*.parquet"):
                p.unlink()
        self.folder.mkdir(parents=True, exist_ok=True)
        meta.write_text(json.dumps({"fingerprint": fingerprint, "n_cases": n_cases}) + "\n")
        self._next = 1 + max((int(p.stem.split("-")[1]) for p in self._parts()), default=0)

    @property
    def schema(self):
        """Fixed column types (every part alike): case int64, converged bool, error and the
        ``text_columns`` string, every other column float64 (NaN where a failed case has no
        value)."""
        import pyarrow as pa

        kinds = {"case": pa.int64(), "converged": pa.bool_(), "error": pa.string()}
        kinds.update({c: pa.string() for c in self.text_columns})
        cols = ["case"] + [c for c in self.columns if c != "case"]
        return pa.schema([(c, kinds.get(c, pa.float64())) for c in cols])

    def _parts(self) -> list[Path]:
        return sorted(self.folder.glob("part-*.parquet"))

    def done_cases(self) -> set[int]:
        import pyarrow.parquet as pq

        done: set[int] = set()
        for p in self._parts():
            done.update(pq.read_table(p, columns=["case"]).column("case").to_pylist())
        return done

    def append(self, rows: list[dict[str, Any]]) -> None:
        """Write one part with ``rows`` (atomically: temporary file, then rename)."""
        if not rows:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table({c: [r.get(c) for r in rows] for c in self.schema.names},
                         schema=self.schema)
        path = self.folder / f"part-{self._next:06d}.parquet"
        tmp = path.with_suffix(".tmp")
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        self._next += 1

    def table(self):
        return read_table(self.folder)


def read_table(folder: str | Path):
    """All finished rows of a study folder (or a single Parquet file), one per case,
    sorted by case, as a pyarrow Table."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    folder = Path(folder)
    if folder.is_file():
        return pq.read_table(folder)
    parts = sorted(folder.glob("part-*.parquet"))
    if not parts:
        raise UserError(f"results {folder}: no finished cases (no part-*.parquet)")
    t = pa.concat_tables([pq.read_table(p) for p in parts])
    t = t.take(pc.sort_indices(t, sort_keys=[("case", "ascending")]))
    cases = t.column("case").to_numpy()
    keep = [0] + [i for i in range(1, len(cases)) if cases[i] != cases[i - 1]]
    return t.take(pa.array(keep)) if len(keep) != len(cases) else t


def table_differences(a, b, ignore: tuple[str, ...] = ("cost_s",)) -> list[str]:
    """Columns in which two study tables differ (bit for bit; NaN equals NaN), ``ignore``d
    columns (the wall time per case) left out. Empty: identical tables."""
    import numpy as np

    out = []
    if a.column_names != b.column_names:
        return [f"columns differ: {a.column_names} vs {b.column_names}"]
    if a.num_rows != b.num_rows:
        return [f"rows differ: {a.num_rows} vs {b.num_rows}"]
    for c in a.column_names:
        if c in ignore:
            continue
        x = a.column(c).to_numpy(zero_copy_only=False)
        y = b.column(c).to_numpy(zero_copy_only=False)
        same = (np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f"
                else bool(np.all(x == y)))
        if not same:
            out.append(c)
    return out
