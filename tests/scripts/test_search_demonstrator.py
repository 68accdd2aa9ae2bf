"""scripts/search_demonstrator.py scores candidates on fixed episodes and keeps the best one found."""

import json

import numpy as np
import pytest

from tests.script_module import load_script

ONE_CANDIDATE_ON_SEED_3 = (
    "--task diagonal-fold --rounds 1 --population 1 --elite 1 --seeds 3 4 --workers 1".split()
)
"""A search that scores the current Diagonal demonstrator alone, on seed 3 (without and with noise)."""


def load_search():
    return load_script("scripts/search_demonstrator.py")


def test_keywords_round_trip_through_vectors_within_bounds() -> None:
    script = load_search()
    space = script.SEARCH_SPACES["sideways-fold"]
    _, defaults = script.reference_motion("dynacloth/SidewaysFold-v1")
    vector = script.to_vector(space, defaults)
    assert script.to_keywords(space, vector, defaults) == {p.name: defaults[p.name] for p in space}
    wild = script.to_keywords(space, vector + 1e3, defaults)
    assert wild["peak"] == (0.1, 0.35, 0.25) and wild["lift_steps"] == 25
    assert isinstance(wild["swing_steps"], int)


@pytest.fixture(scope="module")
def one_candidate_search(tmp_path_factory):
    """The search of ONE_CANDIDATE_ON_SEED_3: its result, and its keywords scored again on its episodes."""
    script = load_search()
    out = tmp_path_factory.mktemp("search") / "best.json"
    assert script.main([*ONE_CANDIDATE_ON_SEED_3, "--out", str(out)]) == 0
    best = json.loads(out.read_text())
    episodes = script.Episodes("dynacloth/DiagonalFold-v2", "v2", (3,), 0.1)
    return best, script.score(episodes, best["keywords"])


def test_a_search_of_one_candidate_scores_the_current_demonstrator(one_candidate_search) -> None:
    best, rescored = one_candidate_search
    _, defaults = load_search().reference_motion("dynacloth/DiagonalFold-v2")
    assert best["keywords"] == {name: defaults[name] for name in ("lift", "speed", "lower_speed")}
    assert (best["success"], best["worst_distance"]) == rescored
    assert best["success"] == 1.0 and best["worst_distance"] < 0.05  # the carry solves both episodes
    assert best["env_id"] == "dynacloth/DiagonalFold-v2" and np.isclose(best["noise"], 0.1)


def test_fixed_keywords_reach_every_candidate_and_the_result(tmp_path, one_candidate_search) -> None:
    plain_best, plain_score = one_candidate_search
    script = load_search()
    out = tmp_path / "best.json"
    assert script.main([*ONE_CANDIDATE_ON_SEED_3, "--fix", "grasp_at_start=false", "--out", str(out)]) == 0
    best = json.loads(out.read_text())
    assert best["fixed"] == {"grasp_at_start": False}
    fixed = script.Episodes("dynacloth/DiagonalFold-v2", "v2", (3,), 0.1, (("grasp_at_start", False),))
    assert (best["success"], best["worst_distance"]) == script.score(fixed, best["keywords"])
    # The same searched keywords score differently once grasp_at_start is fixed: the fix reached them.
    assert best["keywords"] == plain_best["keywords"]
    assert (best["success"], best["worst_distance"]) != plain_score


@pytest.mark.parametrize(
    ("pair", "message"),
    [
        ("track_gain", "expected NAME=VALUE"),
        ("grip=1", "expected NAME=VALUE"),
        ("lift=0.1", "lift is searched"),
        ("release=maybe", "VALUE must be a number or JSON"),
    ],
)
def test_bad_fixed_keywords_are_refused(tmp_path, capsys, pair, message) -> None:
    script = load_search()
    with pytest.raises(SystemExit):
        script.main(["--task", "diagonal-fold", "--fix", pair, "--out", str(tmp_path / "x.json")])
    assert message in capsys.readouterr().err
