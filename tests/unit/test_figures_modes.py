import numpy as np

from sim.figures.modes import feasibility_border, feasibility_margin, make_figures


def test_feasibility_border_is_symmetric_and_on_the_cone(model, swing_manifold):
    o = swing_manifold.orbit(14.0)
    border = feasibility_border(model, o.states, mu=1.0)
    assert len(border) == 4  # entering and leaving the feasible arc, on both sides of the swing
    xs = np.sort(border[:, 0])
    np.testing.assert_allclose(xs[:2], -xs[2:][::-1], atol=2e-3)  # mirror symmetry of the swing
    np.testing.assert_allclose(feasibility_margin(model, border, 1.0), 0.0, atol=0.3)  # [N], linear interpolation
    # the middle of the swing is feasible, the turning points are not
    g = feasibility_margin(model, o.states, 1.0)
    mid = np.argmin(np.abs(o.states[:, 0]))
    assert g[mid] > 0 > g[0]


def test_fig3_fig4_written(tmp_path, swing_manifold):
    paths = make_figures(tmp_path, swing_manifold)
    assert [p.name for p in paths] == ["fig3_eigenmanifold.png", "fig4_com_paths.png"]
    for p in paths:
        assert p.stat().st_size > 20_000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
