"""Packing files: round trip, layout, atomic writes, files of earlier formats."""
from pathlib import Path

import h5py
import numpy as np
import pytest

import roughjam as rj
from roughjam import LbfgsParams, SineSurface, TriangleSurface
from roughjam.files import atomic_write
from roughjam.protocol import JamParams, jam
from roughjam import storage
from roughjam.storage import PackingFileError, load_packing, save_packing, stored_measurements

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def packing():
    return jam(TriangleSurface(n=100, mu=0.5, eps=0.1), JamParams(N=16), seed=3)


def test_save_load_reevaluate_gives_identical_measurements(packing, tmp_path):
    path = save_packing(tmp_path / "p.h5", packing)
    loaded = load_packing(path)
    assert loaded.analysis.measurements == packing.analysis.measurements
    assert stored_measurements(path) == packing.analysis.measurements
    assert np.array_equal(loaded.config.positions, packing.config.positions)
    assert np.array_equal(loaded.analysis.rattler, packing.analysis.rattler)
    assert loaded.params == packing.params and loaded.surface == packing.surface
    assert loaded.fire == packing.fire and loaded.seed == 3 and loaded.status == "jammed"
    assert loaded.lbfgs == packing.lbfgs


def test_file_is_self_describing_float64(packing, tmp_path):
    path = save_packing(tmp_path / "p.h5", packing)
    with h5py.File(path) as f:
        for name in ("positions", "angles", "radii", "contacts/f_n", "contacts/f_t"):
            assert f[name].dtype == np.float64
        assert f["rattler"].dtype == bool and f["contacts/mobilised"].dtype == bool
        for key in ("box_length", "n", "mu", "eps", "seed", "N", "status", "dphi",
                    "roughjam_version", "phi_J", "z_J", "n_m", "n_rattlers",
                    "energy_per_particle", "max_residual", "pressure"):
            assert key in f.attrs
    assert not list(tmp_path.glob("*.part"))


def test_interrupted_write_leaves_no_file(packing, tmp_path, monkeypatch):
    import roughjam.storage as st

    def boom(f, p):
        f.create_dataset("positions", data=p.config.positions)
        raise KeyboardInterrupt

    monkeypatch.setattr(st, "_write", boom)
    with pytest.raises(KeyboardInterrupt):
        save_packing(tmp_path / "p.h5", packing)
    assert list(tmp_path.iterdir()) == []


def test_files_without_later_fields_load_with_their_old_values(packing, tmp_path):
    path = save_packing(tmp_path / "p.h5", packing)
    with h5py.File(path, "r+") as f:
        from dataclasses import fields
        for name in [f"lbfgs_{k.name}" for k in fields(LbfgsParams)] + ["stop_below_window",
                                                                        "minimiser"]:
            del f.attrs[name]
        del f.attrs["sha256"]                   # files of that time had no digest
    loaded = load_packing(path)
    assert loaded.params.stop_below_window is False and loaded.params.minimiser == "fire"
    assert loaded.lbfgs == LbfgsParams()


def test_a_sine_packing_round_trips(tmp_path):
    p = jam(SineSurface(n=100, mu=0.5), JamParams(N=16), seed=3)
    loaded = load_packing(save_packing(tmp_path / "p.h5", p))
    assert loaded.surface == p.surface and isinstance(loaded.surface, SineSurface)
    assert loaded.analysis.measurements == p.analysis.measurements
    with h5py.File(tmp_path / "p.h5") as f:
        assert f.attrs["model"] == "sine" and "eps" not in f.attrs


def test_work_counts_are_stored_apart(packing, tmp_path):
    loaded = load_packing(save_packing(tmp_path / "p.h5", packing))
    assert (loaded.fire_steps, loaded.lbfgs_evaluations) == (packing.fire_steps, 0)
    assert packing.fire_steps > 0


def test_a_file_of_format_0_1_still_loads():
    """Written by roughjam 0.1.0: no profile attribute, one fire_iterations count."""
    p = load_packing(DATA / "packing-0.1.0.h5")
    with h5py.File(DATA / "packing-0.1.0.h5") as f:
        assert "profile" not in f.attrs and "fire_steps" not in f.attrs
        stored = int(f.attrs["fire_iterations"])
    assert p.surface == TriangleSurface(n=10000, mu=1.0, eps=0.1) and p.jammed
    assert p.fire_steps == stored and p.lbfgs_evaluations == 0
    assert p.fire.parallel_from == 0            # made by the serial engine
    assert p.analysis.measurements == stored_measurements(DATA / "packing-0.1.0.h5")


def test_atomic_write_respects_the_umask_and_keeps_the_old_file_on_error(tmp_path):
    import os

    target = tmp_path / "t.txt"
    target.write_text("old")
    old = os.umask(0o027)
    try:
        atomic_write(target, lambda tmp: tmp.write_text("new"))
    finally:
        os.umask(old)
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640

    def fail(tmp):
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(target, fail)
    assert target.read_text() == "new" and sorted(tmp_path.iterdir()) == [target]
    with pytest.raises(FileExistsError):
        atomic_write(target, lambda tmp: tmp.write_text("x"), overwrite=False)
    assert target.read_text() == "new"


def test_the_main_path_is_exported():
    for name in ("jam", "JamParams", "Packing", "load_packing", "save_packing", "analyse",
                 "minimise", "TriangleSurface", "SineSurface", "load_results"):
        assert hasattr(rj, name), name


# ------------------------------------------------------------------ integrity (digest)

def test_files_of_version_0_2_0_without_a_digest_still_load():
    """Written by roughjam 0.2.0 (a rough and a Coulomb packing): no sha256 attribute."""
    for name in ("packing-0.2.0.h5", "packing-coulomb-0.2.0.h5"):
        with h5py.File(DATA / name) as f:
            assert "sha256" not in f.attrs
        p = load_packing(DATA / name)
        assert p.jammed and p.analysis.measurements == stored_measurements(DATA / name)


@pytest.fixture
def saved(tmp_path):
    """A rough packing saved by this version (with its digest)."""
    return save_packing(tmp_path / "p.h5", load_packing(DATA / "packing-0.2.0.h5"))


@pytest.mark.parametrize("name", ["mu", "eps", "n", "box_length", "phi_J", "seed", "dphi"])
def test_one_changed_bit_of_an_attribute_is_refused(saved, name):
    """One bit (one ulp) of a parameter the results depend on: refused, naming the file."""
    with h5py.File(saved, "r+") as f:
        v = f.attrs[name]
        f.attrs[name] = (np.nextafter(v, np.inf) if isinstance(v, np.floating)
                         else np.int64(v ^ 1))
    with pytest.raises(PackingFileError, match="p.h5.*digest"):
        load_packing(saved)
    for read in (storage.stored_params, storage.stored_measurements, storage.stored_status):
        with pytest.raises(PackingFileError, match="digest"):
            read(saved)


def test_a_change_that_fletcher32_misses_is_refused(saved):
    """Fletcher32 sums 16-bit words modulo 65535: a word 0x0000 turned into 0xFFFF passes it."""
    with h5py.File(saved) as f:
        offset = f["contacts/i"].id.get_chunk_info(0).byte_offset
        first = int(f["contacts/i"][0])
    data = bytearray(saved.read_bytes())
    assert data[offset + 2:offset + 4] == b"\0\0"
    data[offset + 2:offset + 4] = b"\xff\xff"
    saved.write_bytes(bytes(data))
    with h5py.File(saved) as f:             # HDF5 reads it without a complaint
        assert int(f["contacts/i"][0]) == first + 0xFFFF0000
    with pytest.raises(PackingFileError, match="digest"):
        load_packing(saved)


def test_a_removed_or_added_item_is_refused(saved):
    with h5py.File(saved, "r+") as f:
        f.attrs["extra"] = 1.0
    with pytest.raises(PackingFileError, match="digest"):
        load_packing(saved)


def test_damage_anywhere_in_a_coulomb_file_is_one_file_error(tmp_path):
    """Every byte of a Coulomb packing file overwritten in turn (every 23rd): the file loads
    with the same contents or is refused with PackingFileError naming it (never h5py's
    RuntimeError or another exception)."""
    good = load_packing(DATA / "packing-coulomb-0.2.0.h5")
    data = bytearray(save_packing(tmp_path / "c.h5", good).read_bytes())
    victim, refused = tmp_path / "victim.h5", 0
    for k in range(0, len(data), 23):
        damaged = bytearray(data)
        damaged[k] ^= 0x5A
        victim.write_bytes(bytes(damaged))
        try:
            p = load_packing(victim)
        except PackingFileError as e:
            assert "victim.h5" in str(e) and "\n" not in str(e)
            refused += 1
            continue
        assert p.analysis.measurements == good.analysis.measurements
        assert p.config.state == good.config.state and p.surface == good.surface
    assert refused > 50


def test_the_digest_of_a_written_file_is_stored_and_verified(saved):
    with h5py.File(saved) as f:
        assert f.attrs["sha256"] == storage.file_digest(f)
        assert len(f.attrs["sha256"]) == 64
