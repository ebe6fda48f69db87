"""Result files: HDF5 fields on the r–z grid plus an XDMF 3 index for ParaView.

Layout of ``result.h5`` (SI units):

- ``/grid/r``, ``/grid/z``: cell centres [m]; ``/grid/r_edges``, ``/grid/z_edges``: cell faces [m]
- ``/<group>/<field>``: 2-D datasets shaped (nz, nr), z slowest, attribute ``units`` when known;
  groups e.g. ``final``, ``cycle_average``, ``phase_00`` … ``phase_11``
- ``/timeseries/<name>``: 1-D datasets
- root attributes: scalars and strings as is, dicts/lists as JSON strings (names listed in the
  root attribute ``_json_attrs``)

Serial h5py only: the caller gathers the fields to rank 0 and calls these functions there.
"""

import json
import os

import numpy as np

from .atomic import atomic_output, atomic_write_text, to_builtin

#: Units of the standard field names.
FIELD_UNITS = {
    "phi": "1",
    "theta": "m^2/s^2",
    "T_star": "1",
    "u": "m/s",
    "v": "m/s",
    "p": "Pa",
    "n": "1/m^3",
    "rho": "kg/m^3",
    "Omega_star": "1",
}

FORMAT_NAME = "granpetsc-result"
FORMAT_VERSION = 1
_RESERVED = {"grid", "timeseries"}


def edges_from_centres(centres):
    """Cell faces [m] from cell centres: midpoints inside, mirrored half-widths at both ends."""
    c = np.asarray(centres, dtype=float).ravel()
    if c.size == 0:
        raise ValueError("grid needs at least one cell")
    if c.size == 1:
        half = abs(c[0]) if c[0] != 0 else 0.5
        return np.array([c[0] - half, c[0] + half])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate(([c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]))


_LOW_LEVEL = {}   # h5py's low-level modules, the link creation property list, types, spaces


def _low_level():
    """{h5a, h5d, h5s, h5t: h5py's low-level modules, lcpl: link creation property list with
    intermediate groups, string: h5py's variable-length UTF-8 dtype, types: {dtype or
    "string": (file type, memory type)}, spaces: {shape: dataspace}} (made on first use; the
    types and spaces are reused: HDF5 copies them into every object made with them)."""
    if not _LOW_LEVEL:
        import h5py
        from h5py import h5a, h5d, h5p, h5s, h5t

        lcpl = h5p.create(h5p.LINK_CREATE)
        lcpl.set_create_intermediate_group(True)
        lcpl.set_char_encoding(h5t.CSET_UTF8)
        _LOW_LEVEL.update(h5a=h5a, h5d=h5d, h5s=h5s, h5t=h5t, lcpl=lcpl,
                          string=h5py.string_dtype(), types={}, spaces={})
    return _LOW_LEVEL


def _types(ll, dtype, key=None):
    """(file type, memory type) of numpy ``dtype`` as h5py's AttributeManager.create makes
    them: the file type logical, the memory type bit for bit (cached under ``key``, default
    ``dtype``)."""
    key = dtype if key is None else key
    types = ll["types"].get(key)
    if types is None:
        h5t = ll["h5t"]
        types = ll["types"][key] = (h5t.py_create(dtype, logical=True), h5t.py_create(dtype))
    return types


def _space(ll, shape):
    """The simple dataspace of ``shape`` (cached)."""
    space = ll["spaces"].get(shape)
    if space is None:
        space = ll["spaces"][shape] = ll["h5s"].create_simple(shape)
    return space


def put_dataset(group, name, data, attrs=None):
    """``group.create_dataset(name, data=data)`` of a numeric array (contiguous, no filters;
    ``name`` may hold '/': the intermediate groups are made) and its ``attrs`` by h5py's
    low-level API, at half the high-level cost: most of the write time of a small result or
    checkpoint file is h5py's per-object Python (tools/kinetic_z_speed.py). Other data go the
    high-level way."""
    a = np.asarray(data, order="C")
    if a.dtype.kind not in "biuf" or a.ndim == 0:
        group.create_dataset(name, data=data)
        for key, value in (attrs or {}).items():
            group[name].attrs[key] = value
        return
    ll = _low_level()
    ds = ll["h5d"].create(group.id, name.encode("utf-8"), _types(ll, a.dtype)[0],
                          _space(ll, a.shape), lcpl=ll["lcpl"])
    if a.size:
        ds.write(ll["h5s"].ALL, ll["h5s"].ALL, a)
    for key, value in (attrs or {}).items():
        if not _new_attr(ds, key, value):
            group[name].attrs[key] = value


def put_attr(obj, name, value):
    """``obj.attrs[name] = value`` (h5py group, dataset or file) by the low-level API (see
    :func:`put_dataset`) for a new str, bool, number or numeric array; else the high-level way."""
    if not _new_attr(obj.id, name, value):
        obj.attrs[name] = value


def _new_attr(oid, name, value):
    """Create attribute ``name`` = ``value`` on low-level object ``oid``; False (nothing done)
    if it exists or is of another kind than str, bool, number, numeric array."""
    ll = _low_level()
    key = name.encode("utf-8")
    if isinstance(value, str):
        a = np.array(value, dtype=ll["string"])
        types = _types(ll, a.dtype, "string")
    else:
        a = np.asarray(value, order="C")   # (a 0-d array stays 0-d: a scalar attribute)
        if a.dtype.kind not in "biuf":
            return False
        types = _types(ll, a.dtype)
    if ll["h5a"].exists(oid, key):
        return False
    attr = ll["h5a"].create(oid, key, types[0], _space(ll, a.shape))
    attr.write(a, mtype=types[1])
    return True


def _attr_value(value):
    """Convert one attribute value to something h5py stores; returns (value, is_json)."""
    if isinstance(value, (dict, list, tuple)) or value is None:
        return json.dumps(to_builtin(value)), True
    if isinstance(value, np.ndarray):
        return value, False
    if isinstance(value, os.PathLike):
        return os.fspath(value), False
    if isinstance(value, (bool, np.bool_)):
        return bool(value), False
    if isinstance(value, (int, float, str, np.generic)):
        return value, False
    raise TypeError(f"cannot store attribute value of type {type(value).__name__}")


def _set_attrs(obj, attrs):
    json_keys = []
    for key, value in attrs.items():
        stored, is_json = _attr_value(value)
        put_attr(obj, str(key), stored)
        if is_json:
            json_keys.append(str(key))
    if json_keys:
        put_attr(obj, "_json_attrs", json.dumps(json_keys))


def _get_attrs(obj):
    out = {}
    json_keys = set(json.loads(obj.attrs["_json_attrs"])) if "_json_attrs" in obj.attrs else set()
    for key, value in obj.attrs.items():
        if key == "_json_attrs":
            continue
        if isinstance(value, bytes):
            value = value.decode()
        if isinstance(value, np.generic):
            value = value.item()
        if key in json_keys:
            value = json.loads(value)
        out[key] = value
    return out


def write_result(path, r_centres, z_centres, groups, attrs=None, series=None, *, r_edges=None,
                 z_edges=None, length_units="m", writer=None):
    """Write the result file atomically (see module docstring for the layout).

    ``groups``: {group name: {field name: (nz, nr) array, optional "_attrs": {...}}};
    ``attrs``: root attributes; ``series``: {name: 1-D array}.  ``r_edges``/``z_edges`` default to
    :func:`edges_from_centres`.  ``length_units``: the ``units`` of the grid datasets (a model in
    scaled lengths says so, e.g. "1" for z*).  ``writer(f)``, if given, adds a model's own groups
    (not r–z fields, e.g. the DEM's velocity distributions) to the open h5py file inside the
    same atomic write.  Returns ``path``.
    """
    import h5py

    r = np.asarray(r_centres, dtype=float).ravel()
    z = np.asarray(z_centres, dtype=float).ravel()
    nr, nz = r.size, z.size
    re = edges_from_centres(r) if r_edges is None else np.asarray(r_edges, dtype=float).ravel()
    ze = edges_from_centres(z) if z_edges is None else np.asarray(z_edges, dtype=float).ravel()
    if re.size != nr + 1 or ze.size != nz + 1:
        raise ValueError(f"edges must have nr+1={nr + 1} and nz+1={nz + 1} entries")
    # Validate everything before touching the file system.
    for gname, fields in groups.items():
        if gname in _RESERVED or not gname or "/" in gname:
            raise ValueError(f"invalid group name {gname!r}")
        for fname, data in fields.items():
            if fname == "_attrs":
                continue
            if np.shape(data) != (nz, nr):
                raise ValueError(
                    f"{gname}/{fname}: shape {np.shape(data)} is not (nz, nr) = {(nz, nr)}"
                )
    for sname, data in (series or {}).items():
        if np.ndim(data) != 1:
            raise ValueError(f"timeseries {sname!r} must be 1-D, got shape {np.shape(data)}")

    root_attrs = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION}
    root_attrs.update(attrs or {})
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as f:
            grid = f.create_group("grid")
            for name, arr in (("r", r), ("z", z), ("r_edges", re), ("z_edges", ze)):
                put_dataset(grid, name, arr, {"units": length_units})
            for gname, fields in groups.items():
                g = f.create_group(gname)
                for fname, data in fields.items():
                    if fname == "_attrs":
                        _set_attrs(g, data)
                        continue
                    put_dataset(g, fname, np.asarray(data, dtype=float),
                                {"units": FIELD_UNITS[fname]} if fname in FIELD_UNITS else None)
            if series:
                ts = f.create_group("timeseries")
                for sname, data in series.items():
                    put_dataset(ts, sname, np.asarray(data))
            if writer is not None:
                writer(f)
            _set_attrs(f, root_attrs)
    return path


def read_result(path):
    """Read a file written by :func:`write_result`.

    Returns {"r", "z", "r_edges", "z_edges": arrays, "groups": {name: {field: array, "_attrs": {...}}},
    "units": {group: {field: unit}}, "series": {name: array}, "attrs": {...}}.
    """
    import h5py

    out = {"groups": {}, "units": {}, "series": {}}
    with h5py.File(path, "r") as f:
        for name in ("r", "z", "r_edges", "z_edges"):
            out[name] = f["grid"][name][()]
        for gname, g in f.items():
            if gname in _RESERVED:
                continue
            fields = {k: ds[()] for k, ds in g.items() if isinstance(ds, h5py.Dataset)}
            gattrs = _get_attrs(g)
            if gattrs:
                fields["_attrs"] = gattrs
            out["groups"][gname] = fields
            out["units"][gname] = {
                k: (u.decode() if isinstance(u, bytes) else str(u))
                for k, ds in g.items()
                if (u := ds.attrs.get("units")) is not None
            }
        if "timeseries" in f:
            out["series"] = {k: ds[()] for k, ds in f["timeseries"].items()}
        out["attrs"] = _get_attrs(f)
    return out


def _attribute(value):
    """An XML attribute value, quoted and escaped as ElementTree writes it."""
    value = str(value).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    value = value.replace('"', "&quot;").replace("\r", "&#13;").replace("\n", "&#10;")
    return '"' + value.replace("\t", "&#09;") + '"'


def _text(value):
    """XML character data, escaped as ElementTree writes it."""
    return str(value).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _data_item(indent, dims, ref):
    """One HDF DataItem line of the XDMF index."""
    return (f'{indent}<DataItem Dimensions={_attribute(dims)} NumberType="Float" Precision="8" '
            f'Format="HDF">{_text(ref)}</DataItem>')


def write_xdmf(xdmf_path, h5_filename, nr, nz, r_edges, z_edges, groups, times=None):
    """Write an XDMF 3 index of a result file for ParaView, atomically.

    One uniform Grid per entry of ``groups`` ({group: [field names]}) on a 2DRectMesh of
    (nz+1)×(nr+1) nodes, geometry VXVY from ``/grid/r_edges`` and ``/grid/z_edges``, cell-centred
    scalar Attributes ``h5_filename:/group/field``.  ``h5_filename`` should be relative to the XDMF
    file (normally the basename).  With ``times`` ({group: t [s]}) the collection is Temporal
    (groups ordered by time), otherwise Spatial.  The text is built line by line: the document
    ElementTree writes indented by 2 spaces (tests/test_io.py checks it), in less than half its
    time (a steady run's two groups of nine fields, the file left to a ``synced_together``
    block: 0.07 against 0.16 ms, fastest of 100).
    """
    nr, nz = int(nr), int(nz)
    if np.size(r_edges) != nr + 1 or np.size(z_edges) != nz + 1:
        raise ValueError(f"edges must have nr+1={nr + 1} and nz+1={nz + 1} entries")
    h5 = str(h5_filename)
    temporal = times is not None
    names = list(groups)
    if temporal:
        missing = [g for g in names if g not in times]
        if missing:
            raise ValueError(f"times missing for groups {missing}")
        names.sort(key=lambda g: float(times[g]))
    lines = ['<?xml version="1.0" ?>', '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>',
             '<Xdmf Version="3.0">', "  <Domain>",
             '    <Grid Name="result" GridType="Collection" CollectionType='
             f'"{"Temporal" if temporal else "Spatial"}">']
    for gname in names:
        lines.append(f'      <Grid Name={_attribute(gname)} GridType="Uniform">')
        if temporal:
            lines.append(f"        <Time Value={_attribute(repr(float(times[gname])))} />")
        lines += [f'        <Topology TopologyType="2DRectMesh" NumberOfElements="{nz + 1} {nr + 1}" />',
                  '        <Geometry GeometryType="VXVY">',
                  _data_item(" " * 10, nr + 1, f"{h5}:/grid/r_edges"),
                  _data_item(" " * 10, nz + 1, f"{h5}:/grid/z_edges"),
                  "        </Geometry>"]
        for fname in groups[gname]:
            lines += [f'        <Attribute Name={_attribute(fname)} AttributeType="Scalar" '
                      'Center="Cell">',
                      _data_item(" " * 10, f"{nz} {nr}", f"{h5}:/{gname}/{fname}"),
                      "        </Attribute>"]
        lines.append("      </Grid>")
    lines += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    atomic_write_text(xdmf_path, "\n".join(lines))
    return xdmf_path


def field_names(groups):
    """{group: [field names]} of :func:`write_result`'s ``groups`` (all (nz, nr) fields), for
    :func:`write_xdmf`: what :func:`xdmf_groups` reads back from the file written, in its
    (HDF5's name) order."""
    names = {g: sorted(k for k in groups[g] if k != "_attrs") for g in sorted(groups)}
    return {g: fields for g, fields in names.items() if fields}


def xdmf_groups(result_path):
    """{group: [2-D field names]} of a result file, for :func:`write_xdmf`."""
    import h5py

    with h5py.File(result_path, "r") as f:
        groups = {g: [k for k, ds in f[g].items() if isinstance(ds, h5py.Dataset) and ds.ndim == 2]
                  for g in f if g not in _RESERVED}
        return {g: fields for g, fields in groups.items() if fields}


__all__ = [
    "FIELD_UNITS",
    "edges_from_centres",
    "field_names",
    "put_attr",
    "put_dataset",
    "read_result",
    "write_result",
    "write_xdmf",
    "xdmf_groups",
]
