"""The case-pair similarity measures: linear CKA checked by hand, on a network against itself, and
the stored measures (data/similarity/measures.json) and their REPORT.md section against
recomputation.

CKA (Kornblith et al. 2019): 1 for a representation against itself, invariant to orthogonal
transforms and isotropic scaling of either side, not to anisotropic scaling; the values of small
matrices are worked by hand below.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from _fake_study import write_study
from _scripts import load_script
from shipcolav import paths
from shipcolav.analysis import cka, estimates, load, similarity, similarity_measures
from shipcolav.report import sections
from shipcolav.sim.cases import TARGET_CASES

REPO = paths.REPO_ROOT
MEASURES = paths.PAPER_DATA / "similarity" / "measures.json"


# --- Linear CKA on hand-made matrices -----------------------------------------------------------


def test_cka_of_a_representation_with_itself_is_one():
    x = np.random.default_rng(0).normal(size=(20, 5))
    assert cka.linear_cka(x, x) == pytest.approx(1.0, abs=1e-12)
    assert cka.linear_cka(np.eye(4), np.eye(4)) == pytest.approx(1.0, abs=1e-12)


def test_cka_is_invariant_to_rotation_and_isotropic_scaling():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(30, 6))
    y = rng.normal(size=(30, 4))
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))  # an orthogonal matrix
    base = cka.linear_cka(x, y)
    assert cka.linear_cka(x @ q, y) == pytest.approx(base, abs=1e-12)
    assert cka.linear_cka(3.7 * x, 0.01 * y) == pytest.approx(base, abs=1e-12)
    assert cka.linear_cka(x + 5.0, y - 2.0) == pytest.approx(base, abs=1e-12)  # centred
    # An anisotropic scaling is not an orthogonal map: CKA moves.
    stretched = x * np.array([10.0, 1, 1, 1, 1, 1])
    assert abs(cka.linear_cka(stretched, y) - base) > 1e-3


def test_cka_values_worked_by_hand():
    # x = (1, 2, 3, 4) centred is (-1.5, -0.5, 0.5, 1.5); y a linear function of x: CKA 1.
    x = np.array([[1.0], [2.0], [3.0], [4.0]])
    assert cka.linear_cka(x, 2 * x + 1) == pytest.approx(1.0)
    # y = (1, -1, -1, 1) centred is itself and orthogonal to centred x: CKA 0.
    y = np.array([[1.0], [-1.0], [-1.0], [1.0]])
    assert cka.linear_cka(x, y) == pytest.approx(0.0, abs=1e-15)
    # x against [x, y]: ||[x,y]^T x||^2 = (x.x)^2 = 25; ||x^T x|| = 5; ||[x,y]^T[x,y]|| = sqrt(
    # 5^2 + 4^2) (x.x = 5, y.y = 4, x.y = 0) = sqrt(41); CKA = 25 / (5 sqrt 41) = 5 / sqrt 41.
    assert cka.linear_cka(x, np.hstack([x, y])) == pytest.approx(5 / math.sqrt(41))


def test_cka_from_grams_equals_the_feature_space_formula():
    rng = np.random.default_rng(2)
    x, y = rng.normal(size=(15, 40)), rng.normal(size=(15, 3))
    xc, yc = x - x.mean(0), y - y.mean(0)
    direct = (np.linalg.norm(yc.T @ xc) ** 2
              / (np.linalg.norm(xc.T @ xc) * np.linalg.norm(yc.T @ yc)))
    assert cka.linear_cka(x, y) == pytest.approx(direct, rel=1e-12)
    assert math.isnan(cka.linear_cka(np.ones((5, 2)), y[:5]))  # constant: undefined


# --- A network against itself -------------------------------------------------------------------


def _frames(n: int = 12) -> np.ndarray:
    return np.random.default_rng(3).integers(0, 256, size=(n, 84, 84, 3), dtype=np.uint8)


@pytest.mark.data
def test_a_network_against_itself_and_against_its_filters_permuted():
    from shipcolav.study import probing

    net = probing.load_network(paths.BASE_CHECKPOINT)
    frames = _frames()
    acts = probing.activations(net, frames)
    for layer in similarity_measures.MEASURE_LAYERS:
        assert cka.linear_cka(acts[layer], acts[layer]) == pytest.approx(1.0, abs=1e-9)
    # Permuting conv1's filters (and conv2's input channels to match) leaves the network's
    # function as it is and permutes conv1's channels: an orthogonal map, so CKA stays 1.
    permuted = probing.load_network(paths.BASE_CHECKPOINT)
    order = torch.randperm(32, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        trunk = permuted.conv_trunk
        trunk.conv1.weight.copy_(trunk.conv1.weight[order])
        trunk.conv1.bias.copy_(trunk.conv1.bias[order])
        trunk.conv2.weight.copy_(trunk.conv2.weight[:, order])
    moved = probing.activations(permuted, frames)
    assert not np.allclose(moved["conv1"], acts["conv1"])
    for layer in similarity_measures.MEASURE_LAYERS:
        assert cka.linear_cka(acts[layer], moved[layer]) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(moved["q"], acts["q"], rtol=1e-4, atol=1e-4)


def test_agreement_is_the_share_of_equal_actions_and_normalised_maps_the_range_to_0_1():
    assert similarity_measures.agreement(np.array([1, 2, 3, 4]), np.array([1, 0, 3, 0])) == 0.5
    assert similarity_measures.agreement(np.array([1, 2, 3, 4]), np.array([1, 0, 3, 0]),
                                np.array([True, True, False, False])) == 0.5
    assert float(similarity_measures.normalised(50.0, 0.0, 100.0)) == 0.5
    assert float(similarity_measures.normalised(-100.0, -100.0, 900.0)) == 0.0


def test_the_shared_initialisation_seed_is_the_base_seed():
    from shipcolav.study import grid_plan

    assert similarity_measures.SHARED_INIT_SEED == grid_plan.BASE_SEED


# --- Similarity against gain, on planted data -----------------------------------------------------


def _planted_measures(cka_by_case: dict[str, float],
                      seeds=(0, 1, 2)) -> similarity_measures.Measures:
    """Measures whose CKA(base, baseline s) is ``cka_by_case[case]`` at every layer and seed."""
    cases = {}
    for case in TARGET_CASES:
        ids = [similarity_measures.BASE_ID, similarity_measures.CEILING_ID,
               *(similarity_measures.baseline_id(case, s) for s in seeds),
               *(similarity_measures.init_id(s) for s in seeds)]
        matrix = np.full((len(ids), len(ids)), 0.5)
        np.fill_diagonal(matrix, 1.0)
        for s in seeds:
            i, j = 0, ids.index(similarity_measures.baseline_id(case, s))
            matrix[i, j] = matrix[j, i] = cka_by_case[case]
        cases[case] = similarity_measures.CaseMeasures(
            case=case, n_frames=3, sources=("random 0",) * 3,
            actions={k: np.zeros(3, dtype=int) for k in ids}, networks=tuple(ids),
            cka={layer: matrix for layer in similarity_measures.MEASURE_LAYERS},
            zero_shot={"outcome": "goal", "return": 1.0}, random_return=0.0,
            scripted_return=1.0, scripted_policy="x", scripted={})
    return similarity_measures.Measures(
        cases=cases, seeds=dict.fromkeys(TARGET_CASES, tuple(seeds)),
        missing=dict.fromkeys(TARGET_CASES, ()), expected_seeds=tuple(seeds), ceiling_seed=1,
        floor_pairs=((0, 1),), probe={}, regenerated={})


@pytest.mark.parametrize("sign, verdict", [(1.0, estimates.SUPPORTED),
                                           (-1.0, estimates.CONTRADICTED)])
def test_similarity_gain_finds_a_planted_relation(tmp_path, sign, verdict):
    order = {"case1": 1.0, "case2": 2.0, "case3": 3.0, "case4": 4.0}
    # Transfer gains grow (or fall) with the case's rank; the baseline gains nothing.
    def mean(case, method, level, episodes):
        gain = 0.0 if method == "baseline" else sign * 200.0 * order[case]
        return np.full(episodes.shape, gain)

    loaded = load.load_study(write_study(tmp_path, mean, seeds=(0, 1, 2), episodes=4))
    m = _planted_measures({c: 0.2 * v for c, v in order.items()})
    sg = similarity.similarity_gain(m, loaded, reps=200)
    assert {r.value for r in sg.rho.values()} == {sign}
    assert sg.verdict == verdict
    assert len(sg.points) == 36 and not [x for x in sg.missing if "runs" in x]


# --- The stored measures --------------------------------------------------------------------------


def _measures() -> similarity_measures.Measures:
    if not MEASURES.is_file():
        pytest.fail(f"{MEASURES} is missing: python -m shipcolav.study.probing measure writes it")
    return similarity_measures.read_measures(MEASURES)


@pytest.mark.data
def test_the_stored_measures_are_whole_and_say_which_seeds_are_in():
    m = _measures()
    assert set(m.cases) == set(TARGET_CASES)
    for case in TARGET_CASES:
        c = m.cases[case]
        assert c.n_frames == m.probe["size"] == len(c.sources)
        assert set(m.seeds[case]) | set(m.missing[case]) == set(m.expected_seeds)
        assert not set(m.seeds[case]) & set(m.missing[case])
        ids = {similarity_measures.BASE_ID, similarity_measures.CEILING_ID,
               *(similarity_measures.baseline_id(case, s) for s in m.seeds[case]),
               *(similarity_measures.init_id(s) for s in m.expected_seeds)}
        assert set(c.networks) == ids and set(c.actions) == ids
        for layer in similarity_measures.MEASURE_LAYERS:
            matrix = c.cka[layer]
            np.testing.assert_allclose(np.diag(matrix), 1.0, atol=1e-8)
            np.testing.assert_allclose(matrix, matrix.T, atol=1e-12)
            assert np.all((matrix >= -1e-9) & (matrix <= 1 + 1e-9))
    # every network measured was regenerated and verified bit-identical
    for case in TARGET_CASES:
        for s in m.seeds[case]:
            assert m.regenerated[f"{case}/baseline/layers=0/seed={s}"]["verified"]
    assert m.regenerated[f"base/baseline/layers=0/seed={m.ceiling_seed}"]["verified"]


@pytest.mark.data
def test_strict_reading_names_every_missing_seed(tmp_path):
    data = json.loads(MEASURES.read_text(encoding="utf-8"))
    data["missing"] = {**data["missing"], "case3": [7]}
    path = tmp_path / "measures.json"
    path.write_text(json.dumps(data))
    with pytest.raises(similarity_measures.MeasuresError, match="case3/baseline/layers=0/seed=7"):
        similarity_measures.read_measures(path, strict=True)


@pytest.mark.data
@pytest.mark.slow
def test_the_stored_probe_set_and_untrained_cka_recompute():
    """Rebuild case 4's probe set (its frames' hash) and recompute, from the committed base
    network and two untrained initialisations, their stored CKA and greedy actions."""
    from shipcolav.study import probing

    m = _measures()
    case = "case4"
    frames, sources = probing.probe_frames(case)
    assert probing._frames_sha256(frames) == m.probe["frames_sha256"][case]
    assert tuple(sources) == m.cases[case].sources
    nets = {similarity_measures.BASE_ID: probing.load_network(paths.BASE_CHECKPOINT),
            similarity_measures.init_id(0): probing.load_network(None, 0),
            similarity_measures.init_id(1): probing.load_network(None, 1)}
    grams = {}
    for name, net in nets.items():
        grams[name], actions, _ = probing.network_grams(net, frames)
        assert actions == list(m.cases[case].actions[name])
    for layer in similarity_measures.MEASURE_LAYERS:
        for a, b in ((similarity_measures.BASE_ID, similarity_measures.init_id(0)),
                     (similarity_measures.init_id(0), similarity_measures.init_id(1))):
            # fp32 sums: another CPU's kernels sum in another order and move the 7th digit
            # (4.5e-7 relative on an AMD EPYC of family 26); a change of code moves far more
            assert cka.cka_from_grams(grams[a][layer], grams[b][layer]) == pytest.approx(
                m.cases[case].pair(layer, a, b), rel=1e-5, abs=1e-8)


# --- The report sections, recomputed --------------------------------------------------------------


def _block(markers: tuple[str, str], page: str | None = None) -> str:
    """The stored section between ``markers``: on appendix ``page``, or in REPORT.md itself."""
    return sections.block(paths.REPORT if page is None else paths.report_page(page), markers)


@pytest.mark.data
def test_the_similarity_section_is_what_the_data_give():
    from shipcolav.analysis import robustness

    script = load_script("similarity")
    m = similarity_measures.read_measures(MEASURES)
    loaded = load.load_study(paths.PAPER_DATA, partial=True)
    names = [n for n in robustness.readings_with_runs() if n != "reference"]
    subsets = {name: similarity_measures.read_measures(MEASURES, subset=name)
               for name in similarity_measures.PROBE_SUBSETS}
    text, sgs = script.section(m, loaded, robustness.load_readings(names), subsets)
    assert _block(script.MARKERS, "similarity_pairs") == sections.on_page(
        "similarity_pairs", text), (
        "REPORT.md's similarity appendix differs from the data: rerun replication/similarity.py")
    assert _block(script.MARKERS_REPORT) == script.report_verdicts(sgs), (
        "REPORT.md's similarity verdicts differ from the data: rerun replication/similarity.py")
    assert sgs["reference"].verdict in (estimates.SUPPORTED, estimates.CONTRADICTED,
                                        estimates.UNDECIDED)


@pytest.mark.data
@pytest.mark.slow
def test_the_summary_section_is_what_the_data_give():
    script = load_script("summary")
    text, _, _ = script.section(load.load_study(paths.PAPER_DATA, partial=True),
                                similarity_measures.read_measures(MEASURES))
    assert _block(script.MARKERS, "rliable") == sections.on_page("rliable", text), (
        "REPORT.md's rliable appendix differs from the data: rerun replication/summary.py")
