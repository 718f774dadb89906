"""MechanismView against a real viser server (no browser): nodes built once, poses mapped right."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import viser
import viser.transforms as vtf

from puu2r_viz.app._scene import COLORS, SATURATED, MechanismView, configure_scene
from puu2r_viz.model import MechanismParams, mechanism_points

PARAMS = MechanismParams()
HOME = PARAMS.home_pose
POSES = [HOME, np.array([0.05, 0.03, -0.28, 0.3])]


def points_at(X: np.ndarray):
    return mechanism_points(PARAMS, X)


@pytest.fixture(scope="module")
def server():
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    configure_scene(srv)
    yield srv
    srv.stop()


def _buffer_len(server: viser.ViserServer) -> int:
    return len(server._websock_server.get_message_buffer().message_from_id)


def test_rails_under_sliders(server: viser.ViserServer) -> None:
    # Rail i passes through A_i along u_i: its zero point is A_i - q_i u_i = c_i.
    view = MechanismView(server.scene, PARAMS, prefix="/t_rails")
    pts = points_at(np.array([0.03, -0.02, -0.32, -0.2]))
    c = view.rails.batched_positions
    np.testing.assert_allclose(c, [[0, PARAMS.W, 0], [PARAMS.W, 0, 0], [0, -PARAMS.W, 0],
                                   [-PARAMS.W, 0, 0]], atol=1e-6)
    R_rail = vtf.SO3(view.rails.batched_wxyzs.astype(float)).as_matrix()
    local_q = np.einsum("nji,nj->ni", R_rail, pts.A - c)  # A_i in the rail mesh frame
    np.testing.assert_allclose(local_q[:, 1:], 0.0, atol=1e-6)
    assert np.all((local_q[:, 0] >= PARAMS.stroke_min) & (local_q[:, 0] <= PARAMS.stroke_max))


def test_updates_create_no_nodes(server: viser.ViserServer) -> None:
    view = MechanismView(server.scene, PARAMS, prefix="/t_nodes")
    ghost = MechanismView(server.scene, PARAMS, prefix="/t_nodes_ghost",
                          color=(120, 200, 255), opacity=0.3, static_parts=False)
    view.set_path(np.random.default_rng(0).normal(size=(50, 3)))
    nodes = set(server.scene._handle_from_node_name)
    for k in range(100):
        t = k / 10
        X = HOME + np.array([0.04 * np.sin(t), 0.04 * np.cos(t), 0.01, 0.2 * np.sin(t / 0.7)])
        pts = points_at(X)
        with server.atomic():
            view.update(pts)
            ghost.update(pts)
            view.trace_append(pts.p)
            view.set_saturation([k % 2 == 0, False, False, k % 3 == 0])
            view.set_warning(k % 5 == 0)
        if k == 10:
            buffered = _buffer_len(server)
    assert set(server.scene._handle_from_node_name) == nodes
    # Same-property updates replace each other in the server's buffer: it does not grow.
    assert _buffer_len(server) <= buffered


@pytest.mark.parametrize("X", POSES, ids=["home", "rotated"])
def test_pose_mapping(server: viser.ViserServer, X: np.ndarray) -> None:
    g = PARAMS
    view = MechanismView(server.scene, g, prefix="/t_map")
    pts = points_at(X)
    view.update(pts)
    np.testing.assert_allclose(view.sliders.batched_positions, pts.A, atol=1e-6)
    # Arm: origin at A_i, local Z along n_i, scaled to L, so its far end lands on B_i.
    R_arm = vtf.SO3(view.arms.batched_wxyzs.astype(float)).as_matrix()
    np.testing.assert_allclose(R_arm[:, :, 2], pts.n, atol=1e-5)
    tip = view.arms.batched_positions + R_arm[:, :, 2] * view.arms.batched_scales[:, 2:3]
    np.testing.assert_allclose(tip, pts.B, atol=1e-5)
    # U joints: 0-3 at A, 4-7 at B, local X = a_i, local Y = b_i.
    R_uj = vtf.SO3(view.ujoints.batched_wxyzs.astype(float)).as_matrix()
    np.testing.assert_allclose(view.ujoints.batched_positions, np.concatenate([pts.A, pts.B]),
                               atol=1e-6)
    np.testing.assert_allclose(R_uj[:4, :, 0], pts.a, atol=1e-5)
    np.testing.assert_allclose(R_uj[4:, :, 1], pts.b, atol=1e-5)
    np.testing.assert_allclose(view.platform.position, pts.p, atol=1e-6)
    yaw = vtf.SO3(np.asarray(view.platform.wxyz, float)).compute_yaw_radians()
    assert yaw == pytest.approx(X[3], abs=1e-6)
    # Upper U joints sit on the bars: B_i - R_bar is the constant offset of the bar mesh.
    np.testing.assert_allclose(pts.B[:2] - view.bars.batched_positions[0],
                               [[-g.r, g.s, 0], [g.r, g.s, 0]], atol=1e-6)


def test_colours_and_trace(server: viser.ViserServer) -> None:
    view = MechanismView(server.scene, PARAMS, prefix="/t_col")
    view.set_saturation([True, False, False, True])
    np.testing.assert_array_equal(view.sliders.batched_colors[[0, 3]], [SATURATED] * 2)
    np.testing.assert_array_equal(view.sliders.batched_colors[1], COLORS["slider"])
    view.set_warning(True)
    assert tuple(view.platform.color) != COLORS["platform"]
    view.set_warning(False)
    assert tuple(view.platform.color) == COLORS["platform"]

    for k in range(2500):
        view.trace_append([0.001 * k, 0.0, -0.3])
    assert view.trace.visible and len(view.trace.points) == 2000 - 1
    view.trace_append([0.001 * 2499 + 1e-4, 0.0, -0.3])  # below the 0.5 mm step: ignored
    assert len(view.trace.points) == 2000 - 1
    view.trace_clear()
    assert not view.trace.visible
    view.set_path(None)
    assert not view.path.visible


@pytest.mark.parametrize("layout", ["pinwheel", "parallel", "roof"])
def test_rails_and_sliders_follow_every_layout(layout: str) -> None:
    """Each rail mesh (built along +X, Z up) is turned onto its layout's rail direction (the
    stroke's side), its zero at c_i; an inclined rail keeps its mesh's Z in the vertical
    plane of the rail."""
    from puu2r_viz.app._scene import _slider_wxyz

    P = dataclasses.replace(MechanismParams(), layout=layout)
    R = vtf.SO3(_slider_wxyz(P)).as_matrix()
    side = np.where(P.stroke_limits()[:, 1] < 0, -1.0, 1.0)
    np.testing.assert_allclose(R[:, :, 0], P.chains.u * side[:, None], atol=1e-12)
    assert np.all(R[:, 2, 2] > 0.5)  # the mesh stays upright
    np.testing.assert_allclose(np.einsum("nij,nj->ni", np.swapaxes(R, 1, 2),
                                         np.tile([0.0, 0.0, 1.0], (4, 1)))[:, 1], 0.0,
                               atol=1e-12)  # no roll about the rail


def _on_segment(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    t = np.clip(np.dot(P - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return bool(np.linalg.norm(a + t * (b - a) - P) < 1e-9)


@pytest.mark.parametrize("layout", ["pinwheel", "parallel", "roof"])
def test_the_fixed_frame_carries_every_rail_of_its_layout_in_one_piece(layout: str) -> None:
    """Every rail has a member above it along its whole length (its own frame's Z, the rail
    direction from the layout); every member's end lies on another member (one connected
    frame); the ring lies around everything, at the highest member."""
    from puu2r_viz.app._scene import FRAME_Z, RAIL_END, _slider_wxyz, frame_members

    P = dataclasses.replace(MechanismParams(), layout=layout, W=0.3)
    start, end = frame_members(P)
    R = vtf.SO3(_slider_wxyz(P)).as_matrix()
    for i in range(4):
        for q in np.linspace(0.0, RAIL_END, 7):  # points of the rail, lifted onto the frame
            pt = P.chains.c[i] + q * R[i, :, 0] + FRAME_Z * R[i, :, 2]
            assert any(_on_segment(pt, a, b) for a, b in zip(start, end, strict=True)), (i, q)
    for k, pt in enumerate([*start, *end]):
        j = k % len(start)
        assert any(_on_segment(pt, a, b) for m, (a, b) in enumerate(zip(start, end, strict=True))
                   if m != j), k
    top = max(start[:, 2].max(), end[:, 2].max())
    ring_xy = np.concatenate([start, end])[:, :2]
    ring = np.abs(np.concatenate([start, end])[:, 2] - top) < 1e-9
    assert ring.any()
    lo, hi = ring_xy[ring].min(0), ring_xy[ring].max(0)
    assert np.all(ring_xy >= lo - 1e-9) and np.all(ring_xy <= hi + 1e-9)


def test_the_pinwheel_frame_is_the_papers_square_ring_with_its_hash_of_beams() -> None:
    from puu2r_viz.app._scene import frame_members

    W = PARAMS.W
    start, end = frame_members(PARAMS)
    spans = {(round(float(a[1]), 6), round(float(min(a[0], b[0])), 3), round(float(max(a[0],
             b[0])), 3)) for a, b in zip(start, end, strict=True) if abs(a[1] - b[1]) < 1e-9}
    outer = max(np.abs(start[:, 0]).max(), np.abs(end[:, 0]).max())
    assert np.all(start[:, 2] == start[0, 2]) and np.all(end[:, 2] == start[0, 2])  # flat
    for y in (W, -W):  # the beams at y = +-W cover the ring's width, as the '#' did
        pieces = sorted((lo, hi) for yy, lo, hi in spans if yy == round(y, 6))
        assert pieces[0][0] == pytest.approx(-outer) and pieces[-1][1] == pytest.approx(outer)
        assert all(b[0] <= a[1] + 1e-9 for a, b in zip(pieces, pieces[1:], strict=False))


def test_the_frame_mesh_is_drawn_from_the_members(server: viser.ViserServer) -> None:
    from puu2r_viz.app._scene import FRAME_SECTION, frame_members

    P = dataclasses.replace(MechanismParams(), layout="roof")
    view = MechanismView(server.scene, P, prefix="/t_frame")
    start, end = frame_members(P)
    Rm = vtf.SO3(view.base.batched_wxyzs.astype(float)).as_matrix()
    sc = view.base.batched_scales
    np.testing.assert_allclose(view.base.batched_positions + Rm[:, :, 0] * sc[:, :1], end,
                               atol=1e-5)  # the unit beam's far end lands on the member's
    np.testing.assert_allclose(sc[:, 1:], np.tile(FRAME_SECTION, (len(start), 1)), atol=1e-6)


def test_payload_cube_hangs_under_the_tool_while_carried(server: viser.ViserServer) -> None:
    from puu2r_viz.app._scene import PAYLOAD_BELOW, PayloadView, payload_side

    view = PayloadView(server.scene, "/test_payload")
    p = np.array([0.01, -0.15, -0.3])
    view.update(p, 0.4, 0.0)
    assert not view.box.visible and view.carried == 0.0
    view.update(p, 0.4, 1.0)
    side = payload_side(1.0)
    assert view.box.visible and view.carried == 1.0 and view.box.scale == pytest.approx(side)
    # its top face touches the tool's tip, PAYLOAD_BELOW under p; turned with the platform
    top = np.asarray(view.box.position) + [0.0, 0.0, side / 2]
    np.testing.assert_allclose(top, p - [0.0, 0.0, PAYLOAD_BELOW], atol=1e-12)
    assert vtf.SO3(np.asarray(view.box.wxyz)).as_rpy_radians().yaw == pytest.approx(0.4)
    # a constant density: the edge goes with the cube root of the mass (within 25-90 mm)
    assert payload_side(0.5) / payload_side(1.0) == pytest.approx(0.5 ** (1 / 3))
    assert payload_side(1e-6) == 0.025 and payload_side(100.0) == 0.09
    view.update(p, 0.0, 0.0)
    assert not view.box.visible
    view.remove()
