"""Coulomb friction (ropefem.fem.friction): regularised stick-slip on the penalty contact rows.

References and tolerances (each test states its own):
* Gross slip: Amontons-Coulomb law - once every contact point slides, the tangential reaction
  is mu N (Coulomb 1785; Johnson, Contact Mechanics 1985, sec. 7.1).  1 %.
* Stick below mu N: no relative slip beyond the penalty regularisation, and the body's
  tangential response tends to that of the same block bonded to the base (the no-slip limit)
  as the penalties grow: the excess compliance falls like 1 / penalty (20 %) and is below 1 %
  at penalty factor 100.
* mu = 0: the frictionless solution (newton.solve_contact) is recovered to 1e-8.
* Cattaneo-Mindlin (Cattaneo 1938; Mindlin 1949; Johnson 1985 sec. 7.2, eq. 7.19-7.22 for two
  cylinders): under P and then Q < mu P the stick zone is |x| < c = b sqrt(1 - Q / (mu P)) and
  q(x) = mu p0 [sqrt(1 - x^2/b^2) - (c/b) sqrt(1 - x^2/c^2)] inside it.  b is measured on the
  same FE solution; c within 5 % (the stick/slip boundary is resolved to ~h/2 = b/16 per side).
  The traction's EVEN part is compared with Cattaneo: the two identical mirrored cylinders
  make q even in x, and the odd part is the frozen-reference-normal error of the small-sliding
  formulation (the pressure acts along the reference master normal, tilted by x/R across the
  strip, and friction has to balance that odd x-traction p x/R first; see docs/fem-contact.md,
  Friction): |even part - Cattaneo| < 0.05 mu p(x) for |x| < 0.6 b.  The bias scales with
  (b/R)/mu, so the test runs mu = 0.25 at b/R = 1/20 (bias <= 0.2 mu p); measured at mu = 0.12 on
  the same mesh: c/b = 0.662 (Cattaneo 0.707) and the stick zone shifted by 0.1 b.
"""

import numpy as np
import pytest

from ropefem.fem.contact import assemble_operator
from ropefem.fem.friction import SLIP, STICK, build_friction, mu_per_row
from ropefem.fem.frictional import solve_frictional
from ropefem.fem.newton import NewtonOptions, solve_contact
from ropefem.fem.solvers import get_solver
from ropefem.verification.cases import TINY_1X6_TOML
from ropefem.verification.friction_cases import block_controls, block_on_plane, cattaneo_cylinders

A = 1e-3  # block edge (m)
MU = 0.12  # seed's wire-wire value
MU_C = 0.25  # seed's wire-sheave value (Cattaneo test; see the module docstring for mu = 0.12)


def test_full_slip_tangential_reaction_is_mu_N():
    b = block_on_plane(0.3, edge_m=A)
    N = 100e6 * A * A  # 100 MPa mean pressure
    fr = build_friction(b["op"], MU)
    assert np.all(fr.eps_t == b["op"].eps)  # default: eps_T = eps_N (= 10 E / h)
    # press, then drag the plate 2 um (>> the stick range mu p / eps_T ~ 1.5 nm and the shear
    # deformation ~ 0.16 um) in three increments
    path = [(1.0, {"press": N, "drag": 0.0})] + [(1.0, {"press": N, "drag": v}) for v in (0.5e-6, 1e-6, 2e-6)]
    res = solve_frictional(
        b["K"],
        np.zeros(b["basis"].N),
        b["op"],
        fr,
        block_controls(b, "displacement"),
        path=path,
        options=NewtonOptions(rtol=1e-10),
    )
    assert res.converged and all(i["iterations"] <= 15 for i in res.increments)
    pressed = res.pressure > 0
    assert pressed.all() and np.all(res.status[pressed] == SLIP)
    assert res.reactions["press"] == pytest.approx(N, rel=1e-9)
    # Coulomb: the plate must pull with mu N to keep the block sliding, 1 %
    assert res.reactions["drag"] == pytest.approx(MU * N, rel=0.01)


def test_stick_below_mu_N_has_no_slip_and_the_bonded_response():
    # nu = 0: pressing alone creates no lateral expansion, hence no tangential traction
    b = block_on_plane(0.0, edge_m=A)
    N = 100e6 * A * A
    Q = 0.3 * MU * N
    fr = build_friction(b["op"], MU)
    path = [(1.0, {"press": N, "drag": 0.0}), (1.0, {"press": N, "drag": Q})]
    res = solve_frictional(
        b["K"],
        np.zeros(b["basis"].N),
        b["op"],
        fr,
        block_controls(b, "force"),
        path=path,
        options=NewtonOptions(rtol=1e-10),
    )
    assert res.converged
    pressed = res.pressure > 0
    assert pressed.all() and np.all(res.status == STICK)
    # no slip: the slip history stays zero; the relative tangential displacement is the
    # penalty's elastic stick |t| / eps_T only
    assert np.abs(res.slip).max() < 1e-12 * A
    gt = np.linalg.norm(fr.tangential_gap(res.u), axis=1)
    assert np.all(gt <= 1.0001 * np.linalg.norm(res.traction, axis=1) / fr.eps_t)
    assert res.reactions["drag"] == pytest.approx(Q, rel=1e-9)
    # the same block bonded to the base (all bottom DOFs held): the no-slip limit
    none = assemble_operator([], b["basis"].N)
    bonded = solve_frictional(
        b["K"],
        np.zeros(b["basis"].N),
        none,
        build_friction(none, MU),
        block_controls(b, "force", fixed=np.concatenate([b["top"], b["bot"]])),
        path=[(1.0, {"press": N, "drag": Q})],
        options=NewtonOptions(rtol=1e-12),
    )
    u_b, u_s = bonded.amplitudes["drag"], res.amplitudes["drag"]
    # the penalty interface adds compliance (u_s > u_b: 4.8 % with the default factor 10, mostly
    # the normal penalty letting the base rock under the moment Q H); it vanishes like
    # 1 / penalty: with 10x stiffer penalties (normal and tangential) the excess drops tenfold
    # (20 %) and the drag displacement is the bonded one within 1 %
    b100 = block_on_plane(0.0, edge_m=A, penalty_factor=100.0)
    res100 = solve_frictional(
        b100["K"],
        np.zeros(b100["basis"].N),
        b100["op"],
        build_friction(b100["op"], MU),
        block_controls(b100, "force"),
        path=path,
        options=NewtonOptions(rtol=1e-10),
    )
    u_s100 = res100.amplitudes["drag"]
    assert res100.converged and np.all(res100.status == STICK)
    assert u_b < u_s100 < u_s
    assert (u_s100 - u_b) == pytest.approx(0.1 * (u_s - u_b), rel=0.2)
    assert u_s100 == pytest.approx(u_b, rel=0.01)


def test_mu_zero_recovers_frictionless():
    b = block_on_plane(0.3, edge_m=A)
    N = 100e6 * A * A
    ctl = block_controls(b, "displacement")
    ctl.value = [N, 1e-6]
    ref = solve_contact(b["K"], np.zeros(b["basis"].N), b["op"], ctl, get_solver("direct"), NewtonOptions(rtol=1e-12))
    fr = build_friction(b["op"], 0.0)
    res = solve_frictional(b["K"], np.zeros(b["basis"].N), b["op"], fr, ctl, steps=2, options=NewtonOptions(rtol=1e-12))
    assert ref.converged and res.converged
    assert np.linalg.norm(res.u - ref.u) <= 1e-8 * np.linalg.norm(ref.u)
    assert np.abs(res.traction).max() == 0.0
    assert abs(res.reactions["drag"]) < 1e-8 * N


def test_mu_per_pair_kind():
    # wire-sheave value where the master is the sheave or a rigid obstacle, wire-wire otherwise
    b = block_on_plane(0.3, edge_m=A)
    assert np.all(mu_per_row(b["op"], 0.12, 0.25) == 0.25)


# ------------------------------------------------------------------ Cattaneo-Mindlin


@pytest.fixture(scope="module")
def cattaneo():
    return cattaneo_cylinders(MU_C, ratio=0.5, R_m=4e-3, b_m=0.2e-3, elements_per_b=8)


def test_cattaneo_mindlin_stick_zone(cattaneo):
    s = cattaneo
    res, op = s["res"], s["op"]
    assert res.converged and all(i["iterations"] <= 15 for i in res.increments)
    # pressing identical cylinders produces no slip (Johnson 1985 sec. 7.2: no normal-tangential coupling)
    assert res.increments[0]["slip"] == 0
    p, w, x, tx, b_fe = res.pressure, op.w, s["x"], s["tx"], s["b_fe"]
    on = p > 0
    assert b_fe == pytest.approx(0.2e-3, rel=0.05)  # Hertz (P1 here)
    # equilibrium: the tangential tractions carry Q (0.5 %: the normals tilt by up to b/R = 5 %,
    # the pressure's x components cancel by symmetry only to the mesh's asymmetry)
    assert s["Q_fe"] == pytest.approx(s["Q"], rel=5e-3)
    assert s["c_fe"] == pytest.approx(s["c_ref"], rel=0.05)
    # the stick zone's centre: within b / 10 of the middle (the frozen-normal bias shifts it)
    assert abs(s["stick_centre_m"]) < 0.1 * b_fe
    # even part of the traction, in units of mu p at the bin centre, vs Cattaneo inside |x| < 0.6 b
    c_ref = s["c_ref"]
    edges = np.linspace(0, 0.6 * b_fe, 7)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sp_, sm_ = on & (x >= lo) & (x < hi), on & (-x >= lo) & (-x < hi)
        mean = lambda v, m: np.sum(v[m] * w[m]) / np.sum(w[m])
        xm = 0.5 * (lo + hi)
        qe = -0.5 * (mean(tx, sp_) + mean(tx, sm_))
        pe = 0.5 * (mean(p, sp_) + mean(p, sm_))
        cattaneo_ratio = 1 - (c_ref / b_fe) * np.sqrt(1 - (xm / c_ref) ** 2) / np.sqrt(1 - (xm / b_fe) ** 2)
        assert qe / (MU_C * pe) == pytest.approx(cattaneo_ratio, abs=0.05)
    # outside the stick zone every pressed point is at the Coulomb limit
    slip = on & (res.status == SLIP)
    assert slip.any()
    assert np.allclose(np.linalg.norm(res.traction[slip], axis=1), MU_C * p[slip], rtol=1e-9)


# ------------------------------------------------------------------ straight 1x6 strand

STRAND = TINY_1X6_TOML.replace('name = "tiny-1x6"', 'name = "tiny-1x6-friction"')


def test_strand_with_seed_friction_stays_close_to_frictionless(tmp_path):
    """Utting & Jones' 1x6 geometry (30 mm, P1, coarse), fixed ends, 20 kN, mu = 0.12 (seed).

    Guaranteed: the plate reaction is the applied force, the wire section forces add up to it
    (equilibrium, 1 %), the Coulomb inequality |t| <= mu p at every point and hence the pair's
    tangential force <= mu x its normal force.  Expected (not a law): with fixed ends the helices
    hardly slide along the core, so the strand's axial strain stays within 1 % of the
    frictionless one (Costello's frictionless theory, which the FE matches within 3 % in
    tests/test_strand_costello.py, describes tests on real, frictional strands)."""
    from geometry import build_mesh
    from ropefem.case import load_case
    from ropefem.fem import solve_case

    p0, p1 = tmp_path / "f0.toml", tmp_path / "f1.toml"
    p0.write_text(STRAND)
    p1.write_text(STRAND + "[contact]\nfriction = true\nfriction_load_steps = 2\n")
    c0, c1 = load_case(p0), load_case(p1)
    mesh = build_mesh(c0, cache_dir=tmp_path / "cache", progress=False)
    r0 = solve_case(c0, mesh, progress=False).results.to_json()
    r1 = solve_case(c1, mesh, progress=False).results.to_json()
    assert r0["converged"] and r1["converged"]
    assert r1["reaction_force_N"] == pytest.approx(20000.0, rel=1e-9)
    assert sum(w["axial_force_N"] for w in r1["wires"]) == pytest.approx(20000.0, rel=0.01)
    fr = r1["contact"]["friction"]
    assert fr["mu_wire_wire"] == 0.12 and fr["load_increments"] == 2
    loaded = [p for p in r1["contact_pairs"] if p["contact_force_N"] > 0]
    assert loaded
    for p in loaded:
        assert p["mu"] == 0.12
        assert p["max_traction_to_coulomb_limit"] <= 1.0 + 1e-6
        assert p["tangential_force_N"] <= 0.12 * p["contact_force_N"] * (1 + 1e-6)
        assert 0.0 <= p["stick_fraction"] <= 1.0
    assert r1["axial_strain"] == pytest.approx(r0["axial_strain"], rel=0.01)
    assert r1["axial_strain_mid"] == pytest.approx(r0["axial_strain_mid"], rel=0.01)


@pytest.mark.parametrize(
    "extra, key",
    [
        ("[contact]\nfriction = true\nmu_wire_wire = 1.5\n", "contact.mu_wire_wire"),
        ("[contact]\nfriction = true\nmu_wire_sheave = -0.1\n", "contact.mu_wire_sheave"),
        ("[contact]\nfriction = true\nfriction_load_steps = 0\n", "contact.friction_load_steps"),
        ("[contact]\nfriction = true\nfriction_load_steps = 101\n", "contact.friction_load_steps"),
    ],
)
def test_friction_inputs_validated(tmp_path, extra, key):
    from ropefem.case import load_case
    from ropefem.schema import CaseError

    p = tmp_path / "c.toml"
    p.write_text(STRAND + extra)
    with pytest.raises(CaseError, match=key.replace(".", r"\.")):
        load_case(p)


def test_friction_refuses_cg_solvers(tmp_path):
    # the frictional tangent is unsymmetric: CG-based solvers are refused, not silently replaced
    from ropefem.case import load_case
    from ropefem.schema import CaseError

    p = tmp_path / "c.toml"
    p.write_text(
        STRAND.replace('linear_solver = "direct"', 'linear_solver = "amg-cg"') + "[contact]\nfriction = true\n"
    )
    with pytest.raises(CaseError, match=r"solver\.linear_solver"):
        load_case(p)
    p.write_text(STRAND + "[contact]\nfriction = true\nmu_wire_wire = 0.0\n")
    assert load_case(p)["contact"]["friction_load_steps"] == 4
