"""Same seed -> byte-identical tables and data; another seed -> different ones."""
import hashlib


from reprolib.experiments import r1_cartpole_lqr as experiment
from reprolib.pipeline import Run


def artifacts(tmp_path, seed):
    params = experiment.CartpoleLQRParams(seed=seed, n_rollouts=5, horizon=50)
    result = experiment.analyse(params)
    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", params, seed=seed, root=tmp_path)
    paths = [
        run.table(result["pole_zero"], "r1_fig04_poles_zeros"),
        run.table(experiment.trajectory_table(result["states"][0], result["forces"][0], 0.02), "r1_fig05a_lqr_states"),
        run.metrics(result["metrics"], headline=["time_constant_s", "n_unstable_open_loop"]),
        run.path("reports/metrics/r1_10_cartpole_lqr_headline.json"),
        run.arrays("r1/cartpole_lqr_rollouts", states=result["states"], forces=result["forces"]),
    ]
    run.timings()  # wall clock: the one metrics file that may differ
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in paths}


def test_same_seed_gives_byte_identical_artifacts(tmp_path):
    assert artifacts(tmp_path / "a", 3) == artifacts(tmp_path / "b", 3)


def test_another_seed_changes_the_seeded_artifacts(tmp_path):
    a, b = artifacts(tmp_path / "a", 3), artifacts(tmp_path / "b", 4)
    assert a["r1_fig04_poles_zeros.csv"] == b["r1_fig04_poles_zeros.csv"]  # analytic: no randomness
    assert a["r1_fig05a_lqr_states.csv"] != b["r1_fig05a_lqr_states.csv"]
    assert a["cartpole_lqr_rollouts.npz"] != b["cartpole_lqr_rollouts.npz"]
