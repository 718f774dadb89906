"""The export writer: a bundle of files with sensible content, written atomically."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from app_support import lane_names
from browser_support import png_to_array

from puu2r_viz.app._export import write_bundle
from puu2r_viz.app._state import SimulationRunner


@pytest.fixture(scope="module")
def compare_run():
    r = SimulationRunner(playing=False)
    r.set_compare(True)
    r.step(800)
    return r


def test_bundle_files_and_content(compare_run, tmp_path) -> None:
    r = compare_run
    b = write_bundle(tmp_path, r.results(), lane_names(r), r.settings(), r.params,
                     view_png=b"\x89PNG fake", stamp="snap")
    assert b.folder == tmp_path / "snap" and b.zip_path == tmp_path / "snap.zip"
    assert set(b.files) == {"history_aftsmco.csv", "history_pid.csv", "history_smc.csv",
                            "settings.json", "errors.png", "forces.png", "xy_path.png",
                            "view.png", "replay.html"}
    # nothing left under a temporary name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snap", "snap.zip"]

    header = (b.folder / "history_pid.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t_s", "ref_x_m", "ref_y_m"] and "tau_4_N" in header
    assert "dhat_alpha_Nm" in header and "Xdot_alpha_rad_s" in header and "q_1_m" in header
    data = np.loadtxt(b.folder / "history_pid.csv", delimiter=",", skiprows=1)
    assert data.shape == (800, len(header))
    np.testing.assert_allclose(data[:, 0], np.arange(800) * 1e-3, atol=1e-9)
    res = r.results()[1]
    np.testing.assert_allclose(data[:, header.index("X_x_m")], res["X"][:, 0, 0], rtol=1e-8,
                               atol=1e-12)

    s = json.loads((b.folder / "settings.json").read_text())
    assert s["app"]["compare"] is True
    assert [sc["controller"] for sc in s["lanes"]] == ["aftsmco", "pid", "smc"]
    sc = s["lanes"][0]
    for key in ("version", "gains", "mechanism", "plant", "disturbance", "sim", "trajectory"):
        assert key in sc
    assert "seed" in sc["sim"] and s["export"]["lanes"] == ["aftsmco", "pid", "smc"]
    assert set(s["figures"]) == {"aftsmco", "pid", "smc"}

    for name in ("errors.png", "forces.png", "xy_path.png"):
        img = png_to_array((b.folder / name).read_bytes())
        assert img.shape[0] > 300 and img.shape[1] > 300
        assert img[..., :3].std() > 0.05, f"{name} looks blank"

    html = (b.folder / "replay.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html") and "__VISER_EMBED_DATA__" in html
    assert len(html) > 500_000

    with zipfile.ZipFile(b.zip_path) as zf:
        assert sorted(zf.namelist()) == sorted(f"snap/{f}" for f in b.files)
        assert zf.read("snap/settings.json") == (b.folder / "settings.json").read_bytes()


def test_second_bundle_does_not_overwrite(compare_run, tmp_path) -> None:
    r = compare_run
    args = (r.results()[:1], lane_names(r)[:1], r.settings(), r.params)
    b1 = write_bundle(tmp_path, *args, make_replay=False, stamp="same")
    b2 = write_bundle(tmp_path, *args, make_replay=False, stamp="same")
    assert b1.folder != b2.folder and b1.zip_path.exists() and b2.zip_path.exists()
    assert "history.csv" in b2.files and "replay.html" not in b2.files


def test_failed_export_leaves_nothing(compare_run, tmp_path) -> None:
    r = compare_run
    with pytest.raises(ValueError):
        write_bundle(tmp_path, r.results(), ["only-one-name"], r.settings(), r.params,
                     make_replay=False, stamp="bad")
    assert list(tmp_path.iterdir()) == []
