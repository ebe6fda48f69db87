"""``granpetsc sweep collect DIR`` and ``granpetsc sweep status DIR``.

DIR/table.csv has one row per point: ``point``, ``hash``, its parameters, ``status`` and every
scalar of its summary.json flattened with dotted names (``base.T_star``,
``energy_budget.imbalance_rel``; lists such as profiles are left out).  DIR/sweep.nc is the same
as an xarray Dataset: for a product sweep the parameters are its dimensions (one coordinate per
parameter), for a zip sweep the dimension is ``point`` with the parameters as coordinates along it.
Both are written atomically.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from granpetsc.errors import InputError

from . import state

#: Columns before the summary's.
LEAD = ("point", "hash")


def flatten(obj, prefix="") -> dict:
    """Scalars (numbers, strings, booleans, null) of a nested mapping, keyed by dotted names."""
    out = {}
    for k, v in obj.items():
        name = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(flatten(v, name))
        elif v is None or isinstance(v, (bool, int, float, str)):
            out[name] = v
    return out


def rows(directory) -> tuple[dict, list, list]:
    """(manifest, column names, rows as dicts) of the sweep in ``directory``."""
    manifest = state.read_manifest(directory)
    params = list(manifest["parameters"])
    found = state.states(directory, manifest["points"])
    summary_cols = []
    seen = set()
    table = []
    for p in manifest["points"]:
        st, info = found[p["index"]]
        row = {"point": p["index"], "hash": p["hash"], **p["values"], "status": st}
        flat = flatten(info.get("summary") or {})
        flat.pop("status", None)
        if "summary" in info:
            row["run_status"] = info["summary"].get("status")
        for k, v in flat.items():
            name = k if k not in row else f"summary.{k}"
            row[name] = v
            if name not in seen:
                seen.add(name)
                summary_cols.append(name)
        table.append(row)
    columns = [*LEAD, *params, "status", "run_status", *summary_cols]
    return manifest, columns, table


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def write_table(directory) -> Path:
    """Write DIR/table.csv; returns its path."""
    from granpetsc.io.atomic import atomic_write_text

    _, columns, table = rows(directory)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in table:
        w.writerow([_cell(row.get(c)) for c in columns])
    path = Path(directory) / "table.csv"
    atomic_write_text(path, buf.getvalue())
    return path


def _numeric(values) -> bool:
    present = [v for v in values if v is not None]
    return bool(present) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present)


def _coordinate(values):
    """A parameter's values as a 1-D coordinate: list values (``numerics.grid: [[8, 32], ...]``)
    become their table.csv strings, since a coordinate cannot hold a list per point."""
    import numpy as np

    if any(isinstance(v, (list, tuple, dict)) for v in values):
        return np.array([_cell(v) for v in values], dtype=object)
    return np.asarray(values)


def dataset(directory):
    """The sweep as an xarray Dataset (ImportError if xarray is missing)."""
    import numpy as np
    import xarray as xr

    manifest, columns, table = rows(directory)
    params = list(manifest["parameters"])
    skip = set(LEAD) | set(params)
    attrs = {"sweep_file": manifest["sweep_file"], "scene": manifest["scene"], "mode": manifest["mode"],
             "format": "granpetsc-sweep"}
    if manifest["mode"] == "product" and params:
        axes = [list(manifest["parameters"][k]) for k in params]
        shape = tuple(len(a) for a in axes)
        coords = {k: _coordinate(a) for k, a in zip(params, axes)}
        dims = params
    else:
        shape = (len(table),)
        dims = ["point"]
        coords = {"point": np.arange(len(table))}
        for k in params:
            coords[k] = ("point", _coordinate([row[k] for row in table]))
    data = {}
    for c in columns:
        if c in skip:
            continue
        values = [row.get(c) for row in table]
        if _numeric(values):
            arr = np.array([np.nan if v is None else float(v) for v in values]).reshape(shape)
        elif all(v is None or isinstance(v, (str, bool)) for v in values):
            arr = np.array(["" if v is None else str(v) for v in values], dtype=object).reshape(shape)
        else:
            continue
        data[c] = (dims, arr)
    data["hash"] = (dims, np.array([row["hash"] for row in table], dtype=object).reshape(shape))
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_dataset(directory) -> Path:
    """Write DIR/sweep.nc atomically; returns its path (ImportError without xarray)."""
    from granpetsc.io.atomic import atomic_output

    ds = dataset(directory)
    path = Path(directory) / "sweep.nc"
    with atomic_output(path) as tmp:
        try:
            ds.to_netcdf(tmp)
        except (ValueError, ImportError):  # no netCDF4: scipy's netCDF3 has no strings
            strings = [k for k, v in ds.data_vars.items() if v.dtype == object]
            ds.drop_vars(strings).to_netcdf(tmp, engine="scipy")
    return path


def collect(directory, out=print) -> int:
    """``granpetsc sweep collect DIR``."""
    directory = Path(directory)
    table = write_table(directory)
    out(f"wrote {table}")
    try:
        nc = write_dataset(directory)
        out(f"wrote {nc}")
    except ImportError as exc:
        out(f"sweep.nc not written: {exc.name or exc} is not installed (Debian: apt-get install "
            "python3-xarray python3-netcdf4); table.csv has the same data.")
    return 0


def status(directory, out=print) -> int:
    """``granpetsc sweep status DIR``: counts and one line per point."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"sweep directory {str(directory)!r} not found. Give the directory of "
                         "`granpetsc sweep SWEEP.yaml -o DIR`.")
    manifest = state.read_manifest(directory)
    found = state.states(directory, manifest["points"])
    counts = dict.fromkeys(state.STATES, 0)
    for st, _ in found.values():
        counts[st] += 1
    out(f"{manifest['sweep_file']}: {len(found)} points: {counts['done']} done, {counts['running']} "
        f"running, {counts['failed']} failed, {counts['todo']} to do")
    for p in manifest["points"]:
        st, info = found[p["index"]]
        extra = ""
        if st == "todo" and info.get("wall_limited"):
            extra = " (wall-time limit: resumable)"
        elif st == "todo" and info.get("resumable"):
            extra = " (checkpoint: resumable)"
        elif st == "failed":
            extra = f" (exit {info.get('record', {}).get('exit_code')})"
        label = ", ".join(f"{k}={v}" for k, v in p["values"].items())
        out(f"  {p['index']:4d}  {p['hash']}  {st + extra:<28} {label}")
    return 0
