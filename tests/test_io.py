"""Atomic writes, HDF5 result round trip and XDMF index (granpetsc.io).

Every test writes only below its own per-process ``tmp_path``, so the file is rank-agnostic under
``mpiexec -n 2 python -m pytest``.
"""

import json
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from granpetsc.io.atomic import (atomic_output, atomic_write_text, synced_together, write_json,
                                 write_yaml)
from granpetsc.io.hdf5 import (edges_from_centres, field_names, put_attr, put_dataset, read_result,
                               write_result, write_xdmf, xdmf_groups)

h5py = pytest.importorskip("h5py")


class Boom(RuntimeError):
    pass


def test_atomic_output_success(tmp_path):
    target = tmp_path / "result.h5"
    with atomic_output(target) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.name == f".result.h5.tmp-{os.getpid()}"
        tmp.write_bytes(b"payload")
        assert not target.exists()
    assert target.read_bytes() == b"payload"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.h5"]


def test_atomic_output_leaves_nothing_on_exception(tmp_path):
    target = tmp_path / "result.h5"
    with pytest.raises(Boom):
        with atomic_output(target) as tmp:
            tmp.write_bytes(b"half")
            raise Boom
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_keeps_old_file_on_exception(tmp_path):
    target = tmp_path / "summary.json"
    atomic_write_text(target, "old")
    with pytest.raises(Boom):
        with atomic_output(target) as tmp:
            tmp.write_text("new, half")
            raise Boom
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_synced_together_renames_at_the_end(tmp_path):
    """Within the block the files stay under their temporary names; at its end all appear (the
    old contents replaced), the last write of a path written twice winning."""
    atomic_write_text(tmp_path / "b.txt", "old")
    with synced_together():
        atomic_write_text(tmp_path / "a.txt", "A")
        with synced_together():                      # nested: joins the outer block
            atomic_write_text(tmp_path / "b.txt", "B")
        atomic_write_text(tmp_path / "a.txt", "A2")
        assert not (tmp_path / "a.txt").exists() and (tmp_path / "b.txt").read_text() == "old"
    assert (tmp_path / "a.txt").read_text() == "A2" and (tmp_path / "b.txt").read_text() == "B"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_synced_together_renames_nothing_on_exception(tmp_path):
    atomic_write_text(tmp_path / "b.txt", "old")
    with pytest.raises(Boom):
        with synced_together():
            atomic_write_text(tmp_path / "a.txt", "A")
            atomic_write_text(tmp_path / "b.txt", "B")
            raise Boom
    assert [p.name for p in tmp_path.iterdir()] == ["b.txt"]
    assert (tmp_path / "b.txt").read_text() == "old"


def test_write_result_crash_leaves_no_file(tmp_path):
    target = tmp_path / "result.h5"
    with pytest.raises(ValueError):  # wrong shape: rejected before writing
        write_result(target, [0.5, 1.5], [0.5], {"final": {"phi": np.zeros((2, 2))}}, {})
    assert list(tmp_path.iterdir()) == []
    # crash half way through the HDF5 write: a field that is not numeric
    bad = {"final": {"phi": np.zeros((1, 2)), "theta": np.array([["x", "y"]], dtype=object)}}
    with pytest.raises((ValueError, TypeError)):
        write_result(target, [0.5, 1.5], [0.5], bad, {})
    assert list(tmp_path.iterdir()) == []


def test_write_json_numpy_and_nan(tmp_path):
    obj = {"a": np.float64(1.5), "b": np.arange(3), "c": float("nan"), "d": [np.int32(4), np.inf],
           "e": {"f": np.bool_(True)}, "g": (1, 2)}
    write_json(tmp_path / "s.json", obj)
    text = (tmp_path / "s.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert text.startswith("{\n  ")
    assert json.loads(text) == {"a": 1.5, "b": [0, 1, 2], "c": None, "d": [4, None],
                                "e": {"f": True}, "g": [1, 2]}


def test_write_yaml_round_trip(tmp_path):
    yaml = pytest.importorskip("yaml")
    mapping = {"model": "kinetic_rz", "grains": {"count": np.int64(110), "diameter": np.float64(2.04e-3)},
               "grid": np.array([16, 64])}
    write_yaml(tmp_path / "scene.yaml", mapping)
    back = yaml.safe_load((tmp_path / "scene.yaml").read_text())
    assert back == {"model": "kinetic_rz", "grains": {"count": 110, "diameter": 2.04e-3}, "grid": [16, 64]}
    assert list(back) == ["model", "grains", "grid"]


def _sample(nr=4, nz=6):
    dr, dz = 1e-3, 2e-3
    r = (np.arange(nr) + 0.5) * dr
    z = (np.arange(nz) + 0.5) * dz
    zz, rr = np.meshgrid(z, r, indexing="ij")
    fields = {"phi": 0.3 * np.exp(-zz / 5e-3), "theta": 0.01 + rr, "u": rr * zz, "v": -zz,
              "p": 10 + zz}
    groups = {"final": dict(fields), "cycle_average": dict(fields, T_star=fields["theta"] / 0.02)}
    for k in range(12):
        groups[f"phase_{k:02d}"] = dict(fields, _attrs={"phase": 2 * math.pi * k / 12, "index": k})
    attrs = {"model": "kinetic_rz", "ranks": 2, "d": 2.04e-3, "periodic": True,
             "grains": {"initial": 110.0, "final": 109.99}, "grid": [nr, nz]}
    series = {"t": np.linspace(0, 1, 11), "grains": np.full(11, 110.0)}
    return r, z, groups, attrs, series


def test_result_round_trip(tmp_path):
    r, z, groups, attrs, series = _sample()
    path = tmp_path / "result.h5"
    write_result(path, r, z, groups, attrs, series)
    assert [p.name for p in tmp_path.iterdir()] == ["result.h5"]
    res = read_result(path)
    np.testing.assert_array_equal(res["r"], r)
    np.testing.assert_array_equal(res["z"], z)
    np.testing.assert_allclose(res["r_edges"], np.arange(5) * 1e-3, atol=1e-18)
    np.testing.assert_allclose(res["z_edges"], np.arange(7) * 2e-3, atol=1e-18)
    assert set(res["groups"]) == set(groups)
    for g, fields in groups.items():
        for name, data in fields.items():
            if name == "_attrs":
                assert res["groups"][g]["_attrs"] == data
            else:
                assert res["groups"][g][name].shape == (6, 4)
                np.testing.assert_array_equal(res["groups"][g][name], data)
    assert res["units"]["final"] == {"phi": "1", "theta": "m^2/s^2", "u": "m/s", "v": "m/s", "p": "Pa"}
    assert res["units"]["cycle_average"]["T_star"] == "1"
    for k, v in series.items():
        np.testing.assert_array_equal(res["series"][k], v)
    for k, v in attrs.items():
        assert res["attrs"][k] == v, k
    assert res["attrs"]["format"] == "granpetsc-result"
    with h5py.File(path, "r") as f:  # dicts are stored as JSON strings
        assert json.loads(f.attrs["grains"]) == attrs["grains"]
        assert f["grid/r"].attrs["units"] == "m"


def test_result_writer_adds_model_groups_in_the_same_atomic_write(tmp_path):
    """A model's own groups (nested, not r–z fields: the DEM's velocity distributions) go in
    through ``writer`` before the file is renamed into place; the field readers skip them, and a
    writer that fails leaves no result file behind."""
    r, z, groups, attrs, series = _sample()
    path = tmp_path / "result.h5"

    def writer(f):
        assert not path.exists()          # still the temporary file
        f.create_group("velocity_distributions/TR1/all").create_dataset("counts", data=[1.0, 2.0])

    write_result(path, r, z, groups, attrs, series, writer=writer)
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f["velocity_distributions/TR1/all/counts"][()], [1.0, 2.0])
    assert list(xdmf_groups(path).items()) == list(field_names(groups).items())   # not the
    # writer's groups
    assert read_result(path)["groups"]["velocity_distributions"] == {}

    def failing(f):
        raise RuntimeError("writer failed")

    other = tmp_path / "other.h5"
    with pytest.raises(RuntimeError):
        write_result(other, r, z, groups, attrs, series, writer=failing)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.h5"]


def test_low_level_writes_equal_h5py_high_level(tmp_path):
    """put_dataset/put_attr store what h5py's create_dataset and attrs[...] = store: the same
    values, HDF5 types (string character set included) and shapes; other kinds and existing
    names go the high-level way."""
    values = {"s": "θ complete", "f": 0.25, "i": 3, "b": True, "nb": np.bool_(False),
              "g": np.float64(2.5), "nan": math.nan, "list": [1, 120], "a": np.arange(3.0),
              "obj": ["a", "b"]}
    data = {"x": np.arange(6.0).reshape(3, 2), "n": np.arange(4), "empty": np.zeros(0),
            "deep/er/y": np.ones(2), "scalar": np.float64(1.5), "flags": np.array([True, False])}

    def stored(path):
        out = {}
        with h5py.File(path, "r") as f:
            def visit(name, obj):
                for key in obj.attrs:
                    aid = obj.attrs.get_id(key)
                    t = aid.get_type()
                    out[name, key] = (repr(obj.attrs[key]), aid.shape, t.get_class(),
                                      t.get_cset() if t.get_class() == 3 else None, aid.dtype)
                if isinstance(obj, h5py.Dataset):
                    out[name] = (obj[()].tobytes(), obj.shape, obj.dtype)
            visit("/", f)
            f.visititems(visit)
        return out

    for name, low in (("high.h5", False), ("low.h5", True)):
        with h5py.File(tmp_path / name, "w") as f:
            for key, value in values.items():
                if low:
                    put_attr(f, key, value)
                else:
                    f.attrs[key] = value
            for key, value in data.items():
                if low:
                    put_dataset(f, key, value, {"units": "m"})
                else:
                    f.create_dataset(key, data=value).attrs["units"] = "m"
            if low:
                put_attr(f, "i", 4)                   # an existing name: replaced
            else:
                f.attrs["i"] = 4
    assert stored(tmp_path / "low.h5") == stored(tmp_path / "high.h5")


def test_edges_from_centres():
    np.testing.assert_allclose(edges_from_centres([0.5, 1.5, 2.5]), [0, 1, 2, 3])
    np.testing.assert_allclose(edges_from_centres([0.25]), [0, 0.5])


@pytest.mark.parametrize("temporal", [False, True])
def test_xdmf_well_formed_and_references_exist(tmp_path, temporal):
    r, z, groups, attrs, series = _sample()
    h5 = tmp_path / "result.h5"
    write_result(h5, r, z, groups, attrs, series)
    res = read_result(h5)
    index = xdmf_groups(h5)
    assert set(index) == set(groups)
    times = None
    if temporal:
        index = {g: index[g] for g in ["final"] + [f"phase_{k:02d}" for k in range(3)]}
        times = {g: 0.01 * i for i, g in enumerate(index)}
    xdmf = tmp_path / "result.xdmf"
    write_xdmf(xdmf, "result.h5", 4, 6, res["r_edges"], res["z_edges"], index, times=times)
    root = ET.parse(xdmf).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    coll = root.find("Domain/Grid")
    assert coll.get("GridType") == "Collection"
    assert coll.get("CollectionType") == ("Temporal" if temporal else "Spatial")
    grids = coll.findall("Grid")
    assert [g.get("Name") for g in grids] == list(index)
    with h5py.File(h5, "r") as f:
        for grid in grids:
            topo = grid.find("Topology")
            assert topo.get("TopologyType") == "2DRectMesh"
            assert topo.get("NumberOfElements") == "7 5"
            geom = grid.find("Geometry")
            assert geom.get("GeometryType") == "VXVY"
            vx, vy = geom.findall("DataItem")
            assert vx.text.strip() == "result.h5:/grid/r_edges" and vx.get("Dimensions") == "5"
            assert vy.text.strip() == "result.h5:/grid/z_edges" and vy.get("Dimensions") == "7"
            if temporal:
                assert grid.find("Time") is not None
            names = []
            for att in grid.findall("Attribute"):
                assert att.get("Center") == "Cell"
                item = att.find("DataItem")
                fname, dset = item.text.strip().split(":", 1)
                assert (tmp_path / fname).exists()
                assert dset in f and f[dset].shape == tuple(int(n) for n in item.get("Dimensions").split())
                names.append(att.get("Name"))
            assert names == index[grid.get("Name")]
            for item in geom.findall("DataItem"):
                fname, dset = item.text.strip().split(":", 1)
                assert f[dset].shape == (int(item.get("Dimensions")),)


@pytest.mark.parametrize("temporal", [False, True])
def test_xdmf_text_is_elementtrees_indented_document(tmp_path, temporal):
    """write_xdmf builds its text by hand: it is exactly what ElementTree writes (2-space
    indent) for the tree parsed back from it, with names that need escaping."""
    index = {"final": ["phi", 'a&b<c>"d'], "phase_00": ["theta"], "g\tx": []}
    times = {"final": 0.0, "phase_00": 0.25, "g\tx": 1e-3} if temporal else None
    xdmf = tmp_path / "r&s.xdmf"
    write_xdmf(xdmf, 'r&s "1".h5', 3, 5, np.zeros(4), np.zeros(6), index, times=times)
    text = xdmf.read_text(encoding="utf-8")
    root = ET.fromstring(text.split("\n", 2)[2])
    grids = root.findall("Domain/Grid/Grid")
    assert [g.get("Name") for g in grids] == (["final", "g\tx", "phase_00"] if temporal
                                              else list(index))
    assert grids[0].findall("Attribute")[1].get("Name") == 'a&b<c>"d'
    assert grids[0].find("Attribute/DataItem").text == 'r&s "1".h5:/final/phi'
    ET.indent(root)
    expected = ('<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
                + ET.tostring(root, encoding="unicode") + "\n")
    assert text == expected
