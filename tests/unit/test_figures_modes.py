import numpy as np
import pytest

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


def test_fig3_fig4_written(tmp_path, swing_manifold, saved_figures):
    """Fig. 4 draws each chosen orbit's CoM path (x, z), bold where its GRF is feasible (eq. 8: every feasible
    point with a non-negative margin, every other one NaN), and a dotted border where the margin vanishes."""
    paths = make_figures(tmp_path, swing_manifold)
    assert [p.name for p in paths] == ["fig3_eigenmanifold.png", "fig4_com_paths.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = saved_figures["fig4_com_paths.png"].axes[0]
    model = swing_manifold.model
    energies = [float(t.get_text().removesuffix(" J")) for t in ax.get_legend().get_texts()]
    assert len(energies) == 9 and energies == sorted(energies)
    assert energies[0] == pytest.approx(swing_manifold.orbits[0].energy, abs=0.05)
    assert energies[-1] == pytest.approx(swing_manifold.orbits[-1].energy, abs=0.05)
    lines = ax.lines
    for j, e in enumerate(energies):
        orbit = min(swing_manifold.orbits, key=lambda o: abs(o.energy - e))
        thin, bold = lines[2 * j].get_xydata(), lines[2 * j + 1].get_xydata()
        np.testing.assert_allclose(thin, orbit.states[:, :2])
        feasible = feasibility_margin(model, orbit.states, 1.0) >= 0
        np.testing.assert_allclose(bold[feasible], orbit.states[feasible, :2])
        assert np.isnan(bold[~feasible, 1]).all()
    border = [ln for ln in lines if ln.get_linestyle() == ":"]
    assert len(border) == 2  # one per side of the swing
    for ln in border:
        xy = ln.get_xydata()
        assert len(xy) >= len(swing_manifold.orbits) // 2 and np.all(np.sign(xy[:, 0]) == np.sign(xy[0, 0]))
    fig3 = saved_figures["fig3_eigenmanifold.png"].axes[0]
    assert len(fig3.lines) >= 8  # the orbits drawn on the manifold
