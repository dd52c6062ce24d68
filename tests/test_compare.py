"""``bilateral-bench compare``: the paired statistics, the report, the reward's resistance to gaming, and one
tiny end-to-end comparison with a trained agent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks import cli, runner
from benchmarks import compare as cmp
from benchmarks.episodes import run_episode
from bilateral_env.protocols import PROTOCOLS
from bilateral_env.score import TERMS
from controllers.baselines import ConstantActionPolicy
from controllers.registry import make_policy


class LimpAdmittance(ConstantActionPolicy):
    """U = -1 everywhere: the lowest B and K the action range allows (configs/admittance.yaml:
    B = 800 - 600 = 200 N s/m, K = 2000 - 1700 = 300 N/m), so the slave drifts wherever it is pushed."""

    def __init__(self) -> None:
        super().__init__(-1.0)


# ------------------------------------------------------------------------------------ a synthetic report
def synthetic_results(agent_gain: float, n_pairs: int = 10) -> pd.DataFrame:
    """Fuzzy, stiff and an agent on the first ``n_pairs`` of 2 subjects x 5 seeds of active abduction;
    every metric of fuzzy drawn at random, the agent's score higher by ``agent_gain`` on every episode,
    stiff's equal to fuzzy's."""
    rng = np.random.default_rng(3)
    keys = [{"subject": s, "protocol": "active", "exercise": "abduction", "stage": 6, "master": "ur10", "seed": k,
             "env_id": "BilateralActiveAbduction-v0"} for s in ("S8", "S9") for k in range(5)][:n_pairs]
    fuzzy = pd.DataFrame(keys).assign(**{m: rng.uniform(0.1, 1.0, len(keys)) for m in cmp.METRICS})
    fuzzy["safety_stops"] = 0
    fuzzy["safety_stop_reason"] = None
    agent = fuzzy.copy()
    agent["score"] = fuzzy["score"] + agent_gain
    agent.loc[0, ["safety_stops", "safety_stop_reason"]] = [1, "force limit exceeded"]
    frames = [fuzzy.assign(label="fuzzy"), fuzzy.assign(label="stiff"), agent.assign(label="ppo_a")]
    return pd.concat(frames, ignore_index=True).assign(family="active", hash="0")


def synthetic_comparison(agent_gain: float, n_pairs: int = 10) -> tuple[cmp.Comparison, list[cmp.Agent]]:
    results = synthetic_results(agent_gain, n_pairs)
    agents = [cmp.Agent("ppo_a", Path("runs/ppo_a"), Path("runs/ppo_a/model.zip"), "active", ())]
    table = cmp.stats_table(results)
    return cmp.Comparison(results, table, cmp.verdicts(results, table, agents), ("active", "passive")), agents


def test_report_states_the_verdict_and_the_numbers(tmp_path):
    comparison, agents = synthetic_comparison(0.05)
    [verdict] = comparison.verdicts
    fuzzy_mean = comparison.results.query("label == 'fuzzy'")["score"].mean()
    assert verdict.beats and not verdict.meets_target  # one more safety stop than fuzzy
    assert (verdict.n_pairs, verdict.safety_stops, verdict.fuzzy_safety_stops) == (10, 1, 0)
    assert verdict.difference == pytest.approx(0.05)
    text = cmp.report_markdown(comparison, agents, tmp_path, figures=False)
    assert (f"active, ppo_a: learned beats fuzzy on the composite score (p = {verdict.wilcoxon_p:.2g}, Wilcoxon, "
            f"n = 10; paired t p = {verdict.ttest_p:.2g}; mean difference +0.0500); safety stops 1 vs fuzzy 0"
            in text)
    assert "passive: no trained agent given, nothing to compare" in text
    sd = comparison.results.query("label == 'fuzzy'")["score"].std(ddof=1)
    assert f"| score | {fuzzy_mean:.4f} ± {sd:.4f} | {fuzzy_mean:.4f} ± {sd:.4f} | {fuzzy_mean + 0.05:.4f} ± " in text
    assert verdict.wilcoxon_p == pytest.approx(2 / 2**10)  # exact: all 10 signs positive
    assert (f"| score (higher is better) | +0.0000 (1 / 1) n.s. | +0.0500 (0.002 / {verdict.ttest_p:.2g}) better |"
            in text)
    assert "| ppo_a | 1 | 10 | force |" in text


def test_report_says_does_not_beat_when_worse():
    comparison, _ = synthetic_comparison(-0.05)
    [verdict] = comparison.verdicts
    assert not verdict.beats
    assert verdict.text.startswith("active, ppo_a: does not beat fuzzy on the composite score (p = 0.002,")
    row = comparison.stats.query("label == 'ppo_a' and metric == 'score'").iloc[0]
    assert cmp._effect(row) == "worse"


@pytest.mark.parametrize("n_pairs", [5, 6])
def test_no_verdict_below_six_pairs_where_the_wilcoxon_test_cannot_reach_significance(n_pairs, tmp_path):
    comparison, agents = synthetic_comparison(0.05, n_pairs)
    [verdict] = comparison.verdicts
    # Every pair better: the smallest two-sided p there is at n pairs, 0.0625 at 5 and 0.031 at 6.
    assert verdict.n_pairs == n_pairs and verdict.wilcoxon_p == pytest.approx(2 / 2**n_pairs)
    assert verdict.decidable == verdict.beats == (n_pairs >= 6)
    text = cmp.report_markdown(comparison, agents, tmp_path, figures=False)
    no_verdict = ("active, ppo_a: no verdict: n = 5 pairs, and with n < 6 a two-sided Wilcoxon signed-rank test "
                  "cannot reach p < 0.05 (mean difference +0.0500); safety stops 1 vs fuzzy 0")
    assert (no_verdict in text) == (n_pairs == 5) and (verdict.text == no_verdict) == (n_pairs == 5)
    assert "with fewer than 6 pairs there is no verdict, as the test cannot reach p < 0.05" in text
    row = comparison.stats.query("label == 'ppo_a' and metric == 'score'").iloc[0]
    assert cmp._effect(row) == ("better" if n_pairs >= 6 else "n < 6")


def test_missing_run_dir_or_model_is_refused_before_any_work(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(runner.BadInputError, match="agent run directory not found: .*nowhere"):
        cmp.compare([tmp_path / "nowhere"], out_dir=out)
    run_dir = tmp_path / "half_trained"
    run_dir.mkdir()
    (run_dir / "config.json").write_text(json.dumps({"env_ids": ["BilateralActive-v0"]}))
    with pytest.raises(runner.BadInputError, match="no model file model.zip"):
        cmp.compare([run_dir], out_dir=out)
    assert cli.main(["compare", "--agents", str(run_dir), "--out", str(out)]) == 2
    assert not out.exists()


# ------------------------------------------------------------------------------------ the reward is not gameable
def score_of(policy, env_id: str) -> float:
    protocol = runner.ENV_IDS[env_id][0]
    _, _, scores = run_episode(env_id, policy, 0, subject="S8", stage=PROTOCOLS[protocol].default_stage)
    assert scores["score"] == pytest.approx(sum(scores[f"score_{t}"] for t in TERMS))
    return scores["score"]


@pytest.mark.parametrize("failing, env_id", [
    # Rigid: the robots ignore what the patient intends, which the self protocols are all about.
    ("stiff", "BilateralSelfMimic-v0"),
    # Limp: the slave drifts off the path the passive patient is to be moved along.
    ("limp", "BilateralPassiveAbduction-v0"),
])
def test_rigid_and_limp_schedulers_score_below_fuzzy_where_they_fail(failing, env_id):
    policy = make_policy("stiff") if failing == "stiff" else LimpAdmittance()
    fuzzy, gamed = score_of(make_policy("fuzzy"), env_id), score_of(policy, env_id)
    assert gamed < fuzzy <= 0.0, (failing, env_id, gamed, fuzzy)


# ------------------------------------------------------------------------------------ end to end
@pytest.fixture(scope="module")
def tiny_agent(tmp_path_factory):
    """PPO trained for 640 steps on active abduction: one complete 560-step episode, one learning-curve row."""
    pytest.importorskip("stable_baselines3")
    from agents.config import AGENT_CONFIG_DIR, AgentConfig
    from agents.train import train
    from bilateral_env.config import load_yaml

    data = load_yaml(AGENT_CONFIG_DIR / "ppo_active.yaml")
    data.update({"env_ids": ["BilateralActiveAbduction-v0"], "total_timesteps": 640, "n_envs": 1,
                 "checkpoint_every": 640, "curve_every": 64, "torch_threads": 1})
    data["ppo"].update({"n_steps": 64, "batch_size": 32, "n_epochs": 1})
    data["evaluation"].update({"enabled": False, "subjects": ["S8"], "out_of_range": False, "max_steps": 20})
    run_dir = tmp_path_factory.mktemp("runs") / "tiny_ppo"
    train(AgentConfig.from_dict(data), run_dir, progress=False, command=["test"])
    return run_dir


@pytest.mark.slow
def test_compare_runs_baselines_and_agent_through_the_runner(tiny_agent, tmp_path, frozen_configs_digest):
    out = tmp_path / "compare"
    comparison = cmp.compare([tiny_agent], ["active"], [0], out, workers=1, subjects=["S8"],
                             exercises=["abduction"])
    results = comparison.results
    assert sorted(results["label"]) == ["fixed", "fuzzy", "limp", "nominal", "stiff", "tiny_ppo"]
    assert set(results["env_id"]) == {"BilateralActiveAbduction-v0"} and set(results["subject"]) == {"S8"}
    score = results.set_index("label")["score"]
    [verdict] = comparison.verdicts
    assert verdict.n_pairs == 1
    assert verdict.difference == pytest.approx(score["tiny_ppo"] - score["fuzzy"])
    assert not verdict.beats  # one pair can never be significant: Wilcoxon's smallest p is 1 at n = 1
    assert verdict.text.startswith("active, tiny_ppo: no verdict: n = 1 pairs, and with n < 6")
    stored = runner.load_results(out / "episodes" / "fuzzy")
    assert stored["score"].iloc[0] == pytest.approx(score["fuzzy"])
    text = comparison.markdown_path.read_text()
    assert verdict.text in text
    for name in ("learning_curves_active", "trajectories_active_tiny_ppo", "trajectories_active_fuzzy",
                 "gains_active_stiff"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 10_000
    assert len(pd.read_csv(out / "results.csv")) == 6   # five baselines and the agent, one episode each


def test_a_distilled_student_is_compared_on_its_own_patient(tmp_path):
    """A distillation run (config.json: family, no env_ids) of the v1 patient is compared on the v1 ids,
    the baselines beside it on the same episodes; its score is the env's own summed reward of an
    independent rollout of the same episode."""
    from engine.policies import load_policy
    from engine.rollout import rollout_by_id

    run_dir = Path(__file__).resolve().parents[1] / "models" / "distill_active_seed0"
    agent = cmp.read_agent(run_dir)
    assert (agent.family, agent.patient) == ("active", "v1")
    comparison = cmp.compare([run_dir], ["active"], [0], tmp_path / "out", workers=1, subjects=["S8"],
                             exercises=["abduction"])
    results = comparison.results
    assert set(results["env_id"]) == {"BilateralActiveAbduction-v1"}
    assert set(results["label"]) == {*cmp.BASELINES, "distill_active_seed0"}
    student = results.set_index("label").loc["distill_active_seed0"]
    episode = rollout_by_id("BilateralActiveAbduction-v1", load_policy(run_dir / "model.zip"), 0, subject="S8",
                            stage=int(student["stage"]))
    assert student["score"] == pytest.approx(episode.score, rel=1e-9)
    assert "env ids BilateralActiveAbduction-v1" in comparison.markdown_path.read_text()


def test_agents_of_different_patients_are_refused_before_any_work(tmp_path):
    paper = tmp_path / "paper_agent"
    paper.mkdir()
    (paper / "model.zip").write_bytes(b"")
    (paper / "config.json").write_text(json.dumps({"env_ids": ["BilateralActive-v0"],
                                                   "population": {"subjects": ["S1"]}}))
    student = Path(__file__).resolve().parents[1] / "models" / "distill_active_seed0"
    with pytest.raises(runner.BadInputError, match="agents of different patients"):
        cmp.compare([paper, student], out_dir=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_v2_distillation_run_is_read_as_its_family_on_the_spastic_patient(tmp_path):
    run_dir = tmp_path / "distill_self_v2_seed0"
    run_dir.mkdir()
    (run_dir / "model.zip").write_bytes(b"")
    config = {"family": "self", "patient": "v2", "population": {"subjects": ["S1", "S2"]}}
    (run_dir / "config.json").write_text(json.dumps(config))
    agent = cmp.read_agent(run_dir)
    assert (agent.family, agent.patient, agent.trained_subjects) == ("self", "v2", ("S1", "S2"))
    (run_dir / "config.json").write_text(json.dumps({**config, "patient": "v9"}))
    with pytest.raises(runner.BadInputError, match="patient 'v9' / family 'self': valid patients"):
        cmp.read_agent(run_dir)
