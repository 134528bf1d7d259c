"""Set-up mistakes and systematic errors are caught, and a correct set-up stays quiet.

Each mistake gets a test asserting the warning or refusal; the false-alarm tests run 100 noisy realisations of
correct set-ups (grounded springs with the relative noise model, grounded springs with the coherence model,
a pair between substructures found from the data) and count runs with any set-up warning or unreliable interval.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frfid.checks import evaluate, parse_expectation, parse_max_rel_ci
from frfid.engine import Connection, identify
from frfid.engine.fit import _solve_spd
from frfid.engine.setup_checks import untouched_entries
from tests.conftest import TRUTH, two_mounts
from tests.engine_cases import joined, three_springs

GROUNDS = [Connection.ground(d) for d in TRUTH]
PAIR = "11Z+:101Z+"
SETUP_WORDS = ("missing or misplaced", "swapped", "does not describe", "not determined")


DIAGNOSES = ("states_swapped", "scale_factor", "coupling_missing", "rotations_unmeasured")


def _alarms(res) -> list[str]:
    """Everything a correct set-up must not say: unreliable intervals, set-up warnings, undetermined values, a
    diagnosis."""
    out = [f"diagnosis: {res.diagnosis.cause}"] if res.diagnosis is not None else []
    out += [f"{c.name}: {r}" for c in res.connections for r in c.reasons]
    out += [w for w in res.warnings if any(s in w for s in SETUP_WORDS)]
    out += [f"{c.name}: {k} not determined" for c in res.connections for k, v in c.parameters.items()
            if not np.isfinite(v.std_error)]
    return out


def _report(res) -> dict:
    from frfid.pipeline import IdentifyOptions
    from frfid.report import ReportUnits, build_report

    return build_report(res, {}, IdentifyOptions().settings(), ReportUnits())


def _each_diagnosis_rare(hits: list, runs: int = 100) -> None:
    """Each diagnosis (:data:`DIAGNOSES`) in at most 2 % of the runs of a correct set-up."""
    for cause in DIAGNOSES:
        n = sum(any(a == f"diagnosis: {cause}" for a in alarms) for _, alarms in hits)
        print(f"diagnosis {cause}: {n} of {runs}")
        assert n <= 0.02 * runs, (cause, hits)


# ------------------------------------------------------------------------------------------ false alarms
def _correlated_noise_draws(rng: np.random.Generator):
    """H1 estimates from windowed frames: noise correlated between neighbouring lines (lag 1 ≈ +0.4) and an
    additive floor beside the relative part."""
    from frfid.simulate import Structure, steel_bar, to_frfdata

    s = Structure([steel_bar(n_elements=10)])
    for dof, (k, d) in TRUTH.items():
        s.ground(dof, k, d)
    f = np.linspace(5.0, 800.0, 200)
    dofs = list(TRUTH)
    Hc, Hf = s.receptance(f, dofs), s.without_connections().receptance(f, dofs)
    floor = 0.003 * float(np.median(np.abs(Hf)))
    kern = np.array([0.33, 1.0, 0.33]) / np.sqrt(1.0 + 2 * 0.33**2)

    def correlated(shape: tuple) -> np.ndarray:
        w = (rng.standard_normal((shape[0] + 2, *shape[1:])) + 1j * rng.standard_normal((shape[0] + 2, *shape[1:])))
        return (kern[0] * w[:-2] + kern[1] * w[1:-1] + kern[2] * w[2:]) / np.sqrt(2.0)

    def noisy(H: np.ndarray) -> np.ndarray:
        return H + 0.005 * np.abs(H) * correlated(H.shape) + floor * correlated(H.shape)

    while True:
        yield to_frfdata(f, noisy(Hc), dofs), [to_frfdata(f, noisy(Hf), dofs)], GROUNDS


FALSE_ALARM_CASES = {
    "relative": "two grounded springs, 1 % relative noise, the default noise model",
    "coherence": "three grounded springs from 2e5 to 5e7 N/m, 1 % noise plus a floor, coherence model",
    "correlated": "two grounded springs, noise correlated between neighbouring lines plus a floor",
    "pair-found": "a pair between two substructures, no connection given: found from the data",
}
"""The correct set-ups of :func:`false_alarms`."""


def false_alarms(case: str, runs: int = 100) -> list[tuple[int, list[str]]]:
    """Runs of a correct set-up that raise any set-up warning, unreliable interval or undetermined value (and, for
    ``pair-found``, any other connection than the pair): ``[(run, what it said)]``."""
    if case == "relative":
        rng = np.random.default_rng(11)
        draws = ((*two_mounts(noise=0.01, seed=int(rng.integers(1 << 31)), n_lines=200), GROUNDS)
                 for _ in range(runs))
    elif case == "coherence":
        sc, rng = three_springs(400), np.random.default_rng(12)
        draws = ((*sc.draw(0.01, rng, coherence=(0.01, 20)), sc.connections) for _ in range(runs))
    elif case == "correlated":
        gen = _correlated_noise_draws(np.random.default_rng(14))
        draws = (next(gen) for _ in range(runs))
    else:
        sc, rng = joined(400), np.random.default_rng(13)
        draws = ((*sc.draw(0.02, rng), None) for _ in range(runs))
    hits = []
    for i, (conn, free, conns) in enumerate(draws):
        res = identify(conn, free, conns)
        bad = _alarms(res)
        if case == "pair-found":
            names = [c.name for c in res.connections]
            bad += [f"found {names}"] if names != [PAIR] else []
            assert any(w.startswith("no connection was given: found from the data") and f"--pair {PAIR}" in w
                       for w in res.warnings)
        if bad:
            hits.append((i, bad))
    return hits


@pytest.mark.parametrize("case", list(FALSE_ALARM_CASES))
def test_false_alarms(case: str) -> None:
    """At most 5 of 100 runs of a correct set-up say anything is wrong (docs/checks.md prints the counts)."""
    hits = false_alarms(case)
    assert len(hits) <= 5, hits
    _each_diagnosis_rare(hits)


# ------------------------------------------------------------------------------------------ forgotten --pair
def test_forgotten_pair_is_named_with_a_suggestion() -> None:
    case = joined(400)
    conn, frees = case.draw(0.01, np.random.default_rng(3))
    res = identify(conn, frees, [Connection.ground(d) for d in ("6Z+", "11Z+", "101Z+", "106Z+")])
    msg = [w for w in res.warnings if "seems missing or misplaced" in w]
    assert len(msg) == 1 and "Zc(11Z+,101Z+)" in msg[0] and "try --pair 11Z+:101Z+" in msg[0]
    # the FRF-level check says it too: the coupled prediction misses the measured connected FRFs
    assert any(w.startswith("the identified connections do not reproduce") for w in res.warnings)
    assert "-3.00e+05 N/m" in msg[0]  # the missing spring's value, with the sign Zc's off-diagonal entry has
    assert {c.name for c in res.connections if not c.interval_reliable} == {"11Z+", "101Z+"}
    rep = _report(res)
    with_gate = evaluate(rep, [parse_expectation("11Z+.k=1e5:1e6")], [parse_max_rel_ci("11Z+.k=0.5")])
    assert [i["verdict"] for i in with_gate["items"]] == ["unreliable", "unreliable"]
    # the suspect is found by an entry-by-entry test (lines near FRF zeros cannot drown it)
    suspects = res.diagnostics["untouched"]["suspects"]
    assert [s["dofs"] for s in suspects] == [["11Z+", "101Z+"]]
    assert suspects[0]["stiffness"] == pytest.approx(-3e5, rel=0.02)


def test_untouched_entry_test_is_per_line() -> None:
    """A few lines of huge variance (near FRF zeros) do not hide an entry that is far above its noise elsewhere."""
    n = 300
    rng = np.random.default_rng(0)
    v = np.ones((n, 1))
    v[::10] = 1e12  # every tenth line: a near-zero of the FRFs
    z = (rng.standard_normal((n, 1)) + 1j * rng.standard_normal((n, 1))) * np.sqrt(v / 2) + 20.0
    from frfid.dof import parse_dof

    dofs = [parse_dof("1Z+"), parse_dof("2Z+")]
    mask = np.array([[False, True], [False, False]])
    _, suspects = untouched_entries(z, v, mask, dofs, np.ones(n, bool), 1.0)
    assert len(suspects) == 1 and "try --pair 1Z+:2Z+" in suspects[0].message
    pooled = np.sum(np.abs(z) ** 2) / np.sum(v)  # the old pooled χ² sees nothing
    assert pooled < 2
    _, quiet = untouched_entries(z - 20.0, v, mask, dofs, np.ones(n, bool), 1.0)
    assert quiet == []


def test_several_free_files_without_connections_are_not_all_grounded() -> None:
    case = joined(400)
    conn, frees = case.draw(0.01, np.random.default_rng(4))
    res = identify(conn, frees)
    assert [c.name for c in res.connections] == [PAIR]
    k = res[PAIR]["stiffness"]
    assert k.contains(3e5) and k.std_error < 0.01 * 3e5


# ------------------------------------------------------------------------------------------ models
def test_kdm_on_a_massless_pair_is_not_a_tight_wrong_number() -> None:
    case = joined(400)
    conn, frees = case.draw(0.01, np.random.default_rng(5))
    res = identify(conn, frees, case.connections, model="kdm")
    c = res[PAIR]
    assert c["stiffness"].value == pytest.approx(3e5, rel=0.01) and c["stiffness"].contains(3e5)
    assert c["mass"].contains(0.0)
    assert any("mass is consistent with 0" in w for w in c.warnings)


def test_normal_matrix_scaling_and_undetermined_parameters() -> None:
    w = np.linspace(30.0, 6000.0, 500)
    X = np.column_stack([np.ones_like(w), -(w**2)])  # the kdm basis: columns 1 and ω² (ω⁴ ~ 1e15)
    inv, ok, und = _solve_spd(X.T @ X)
    assert ok and not und.any()
    assert np.allclose(inv @ (X.T @ X), np.eye(2), atol=1e-8)
    X2 = np.column_stack([np.ones_like(w), 2.0 * np.ones_like(w), w])  # two columns the data cannot tell apart
    _, ok2, und2 = _solve_spd(X2.T @ X2)
    assert not ok2 and und2.tolist() == [True, True, False]


# ------------------------------------------------------------------------------------------ swapped / quantity
def test_swapped_files_are_flagged_and_fail_gates() -> None:
    conn, free = two_mounts(noise=0.01, seed=3, n_lines=200)
    res = identify(free, conn, GROUNDS)
    assert res.diagnosis is not None and res.diagnosis.cause == "states_swapped" and res.diagnosis.blocking
    assert "look swapped" in res.diagnosis.headline and "N/m" in res.diagnosis.headline
    assert all(not c.interval_reliable for c in res.connections)
    got = evaluate(_report(res), [parse_expectation("k=-1e9:1e9")])
    assert not got["passed"] and {i["verdict"] for i in got["items"]} == {"unreliable"}


def test_mislabelled_quantity_is_flagged_per_connection() -> None:
    """Mobility labelled as receptance: 'k' is then the damping, with a tight interval — flagged, gates fail."""
    conn, free = two_mounts(noise=0.01, seed=3, n_lines=200)
    jw = 2j * np.pi * conn.frequency[:, None, None]
    res = identify(replace(conn, values=conn.values * jw), replace(free, values=free.values * jw), GROUNDS)
    for c in res.connections:
        assert not c.interval_reliable
        assert any("does not describe the data" in r for r in c.reasons)
    got = evaluate(_report(res), [], [parse_max_rel_ci("k=0.5")])
    assert not got["passed"] and all(i["verdict"] == "unreliable" for i in got["items"])



def test_mislabelled_quantity_on_a_pure_damper_is_flagged() -> None:
    """An undamped bar on one grounded pure damper, mobility labelled as receptance: inv(iωH) differences are
    Zc/(iω) = d exactly, a constant the kd model fits perfectly ('k' = d, tight). Only the FRFs' own phase shows
    it: a passive driving point's receptance never leads the force, and this one does on a quarter of the lines."""
    from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata

    s = Structure([steel_bar(n_elements=10)]).ground("3Z+", 0.0, 80.0)
    f = np.linspace(5.0, 800.0, 300)
    dofs = ["3Z+", "9Z+"]
    rng = np.random.default_rng(4)
    jw = 2j * np.pi * f[:, None, None]
    conn, free = (to_frfdata(f, add_noise(st.receptance(f, dofs), 0.01, rng) * jw, dofs, source=name)
                  for name, st in (("conn", s), ("free", s.without_connections())))
    res = identify(conn, free, [Connection.ground("3Z+")])
    c = res.connections[0]
    assert c["stiffness"].value == pytest.approx(80.0, rel=0.05)  # the damping, read as a stiffness
    assert not c.interval_reliable
    assert any("not the receptance of a passive structure" in r for r in c.reasons)
    assert sum("not the receptance of a passive structure" in w for w in res.warnings) == 2  # both files
    got = evaluate(_report(res), [parse_expectation("k=70:90")])
    assert not got["passed"]


def test_states_in_opposite_phase_conventions_are_flagged() -> None:
    """One file conjugated (or holding accelerance labelled as receptance: a real factor −ω² flips the sign of
    Im H): each file alone is passive, together they disagree. Both conjugated: consistent, no alarm from it."""
    conn, free = two_mounts(noise=0.01, seed=3, n_lines=200)
    res = identify(conn, replace(free, values=np.conj(free.values)), GROUNDS)
    assert any("disagree in the sign of their driving points' phase" in w for w in res.warnings)
    assert all(not c.interval_reliable for c in res.connections)
    both = identify(replace(conn, values=np.conj(conn.values)), replace(free, values=np.conj(free.values)), GROUNDS)
    assert not any("phase" in w for w in both.warnings)


def test_driving_point_phase_stays_quiet_on_noisy_shaker_data() -> None:
    """H1 from a simulated shaker test with 30 % response noise (far noisier than a usable test): the largest
    minority share stays under half the threshold; mobility read as receptance is at twice it."""
    from frfid.engine.setup_checks import PHASE_WRONG_MAX, driving_point_phase
    from frfid.shaker import ShakerTest
    from tests.shaker_cases import grounded
    from tests.shaker_cases import joined as joined_shaker

    rng = np.random.default_rng(8)
    for case in (grounded(512), joined_shaker(512)):
        for _ in range(3):
            conn, frees = case.draw(ShakerTest(response_noise=0.3, coherence=False), rng)
            for d in (conn, *frees):
                assert driving_point_phase(d).wrong < 0.6 * PHASE_WRONG_MAX, d.source
                jw = 2j * np.pi * d.frequency[:, None, None]
                assert driving_point_phase(replace(d, values=d.values * jw)).wrong > 1.5 * PHASE_WRONG_MAX

# ------------------------------------------------------------------------------------------ systematic errors
def test_smooth_distortion_marks_the_interval_unreliable() -> None:
    """A smooth 0.3 % drift of one state's calibration over the band (a sensor's frequency response): the
    parameters estimated from different parts of the band disagree, and the gates fail with that reason."""
    conn, free = two_mounts(noise=0.0005, seed=1)
    f = conn.frequency
    drift = 1.0 + 0.003 * ((f - f[0]) / (f[-1] - f[0]))[:, None, None]
    res = identify(replace(conn, values=conn.values * drift), free, GROUNDS)
    for c in res.connections:
        assert not c.interval_reliable and "stiffness" in c.unreliable
        assert any(r.startswith("systematic misfit of stiffness") for r in c.reasons)
    # the spread of the blocks' estimates bounds the systematic error: the true value lies within the decision
    # interval, a wide range passes on it, and a range the bound straddles is not decided
    for c in res.connections:
        k, bound = c.parameters["stiffness"], c.systematic["stiffness"]["bound"]
        assert k.ci[0] - bound <= TRUTH[c.name][0] <= k.ci[1] + bound
    got = evaluate(_report(res), [parse_expectation("k=1e5:1e6")], [parse_max_rel_ci("k=0.5")])
    assert {i["verdict"] for i in got["items"]} == {"pass"}
    tight = [parse_expectation(f"{n}.k={k * 0.9995}:{k * 1.0005}") for n, (k, _) in TRUTH.items()]
    assert {i["verdict"] for i in evaluate(_report(res), tight)["items"]} <= {"unreliable", "inconclusive"}
    clean = identify(conn, free, GROUNDS)
    assert all(c.interval_reliable for c in clean.connections)
    assert evaluate(_report(clean), [parse_expectation("k=1e5:1e6")])["passed"]


def test_gates_on_a_connection_frfid_cannot_determine_fail() -> None:
    """The issue's case: a stiff spring buried in the noise is 'not determined'; a range gate on it no longer
    passes on the biased value."""
    case = three_springs()
    conn, frees = case.draw(0.01, np.random.default_rng(3), coherence=(3.0, 20))
    res = identify(conn, frees, case.connections)
    assert not np.isfinite(res["19Z+"]["stiffness"].std_error)
    got = evaluate(_report(res), [parse_expectation("19Z+.k=1e6:1e13")], [parse_max_rel_ci("19Z+.k=10")])
    assert [i["verdict"] for i in got["items"]] == ["not determined", "not determined"] and not got["passed"]


def test_several_free_files_and_nothing_to_find_is_refused() -> None:
    """No connection given and none in the data: a refusal naming the options, not grounded springs of noise."""
    from frfid.errors import InputError
    from frfid.simulate import Structure, add_noise, steel_bar, to_frfdata

    a, b = steel_bar(1, 0.6, 10), steel_bar(101, 0.8, 10)
    f = np.linspace(4, 1000, 300)
    da, db = ["6Z+", "11Z+"], ["101Z+", "106Z+"]
    rng = np.random.default_rng(8)
    conn = to_frfdata(f, add_noise(Structure([a, b]).receptance(f, da + db), 0.01, rng), da + db)
    frees = [to_frfdata(f, add_noise(Structure([x]).receptance(f, d), 0.01, rng), d) for x, d in ((a, da), (b, db))]
    with pytest.raises(InputError, match=r"no connection given.*--pair A:B"):
        identify(conn, frees)
