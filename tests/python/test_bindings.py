"""Tests of the Python module `copterhealth` (python/bindings/, docs/python.md).

The module is imported from the build tree: <build>/python, where <build> is
$COPTERHEALTH_BUILD_DIR or build/ in the repository; the CLI of the same build is the reference
the bindings must agree with. Run from the repository root, after the build:
    /usr/bin/python3 -m pytest tests/python
"""

import json
import math
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

np = pytest.importorskip("numpy", reason="the bindings return NumPy arrays (Debian: python3-numpy)")

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("COPTERHEALTH_BUILD_DIR", ROOT / "build"))
CLI = BUILD / "copterhealth"
sys.path.insert(0, str(BUILD / "python"))
try:
    import copterhealth  # noqa: E402
except ImportError as error:  # a build without the module is a failure here, not a skip
    raise ImportError(f"copterhealth module not found in {BUILD / 'python'}: build with pybind11-dev and "
                      f"python3-dev installed (COPTERHEALTH_BUILD_PYTHON=ON): {error}") from error

T = 0.01
# 8 s of the paper scenario: healthy to 6 s, then GPS noise (Table 5).
SHORT = {"duration": 8}
# 25 s: healthy, GPS noise 6-20 s, healthy again.
MEDIUM = {"duration": 25}
SHARED_LOGS = ROOT.parent / "shared" / "data" / "flightlogs"


def run_cli(*args, check=True):
    completed = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, timeout=300)
    if check:
        assert completed.returncode == 0, completed.stderr
    return completed


def cli_error(*args):
    """The message of a CLI refusal: exit code 2 and `copterhealth: error: MESSAGE`."""
    completed = run_cli(*args, check=False)
    assert completed.returncode == 2, completed.stderr
    prefix = "copterhealth: error: "
    assert completed.stderr.startswith(prefix), completed.stderr
    return completed.stderr[len(prefix):].strip()


def read_csv(path):
    """Columns of a CSV by name, empty cells as NaN."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f]
    columns = {}
    for i, name in enumerate(header):
        cells = [row[i] for row in rows]
        try:
            columns[name] = np.array([float(c) if c != "" else np.nan for c in cells])
        except ValueError:
            columns[name] = np.array(cells)
    return columns


@pytest.fixture(scope="module")
def medium_flight(tmp_path_factory):
    """25 s of the paper scenario, from Python and from the CLI (same seed)."""
    directory = tmp_path_factory.mktemp("medium")
    csv = directory / "sim.csv"
    run_cli("simulate", "--scenario", "paper", "--seed", 3, "--set", "duration=25", "--out", csv)
    return copterhealth.simulate("paper", seed=3, overrides=MEDIUM), csv, directory


# ---------------------------------------------------------------------------------------------
# simulate

def test_import_names_the_version_and_the_api():
    assert copterhealth.__version__.count(".") == 2
    for name in ("simulate", "evaluate", "health_degree", "read_ulog", "Estimator", "InputError",
                 "NumericalError"):
        assert hasattr(copterhealth, name), name
    assert issubclass(copterhealth.InputError, ValueError)
    assert issubclass(copterhealth.NumericalError, RuntimeError)


def test_simulate_shapes_dtypes_and_time_axis():
    sim = copterhealth.simulate("paper", seed=3, overrides=SHORT)
    n = 800
    assert set(sim) == {"t", "x_true", "u", "y", "mode_true", "pM"}
    shapes = {"t": (n,), "x_true": (n, 12), "u": (n, 4), "y": (n, 12), "mode_true": (n,), "pM": (n, 3)}
    for key, shape in shapes.items():
        assert sim[key].shape == shape, key
        assert sim[key].flags["C_CONTIGUOUS"], key
    for key in ("t", "x_true", "u", "y", "pM"):
        assert sim[key].dtype == np.float64, key
    assert np.issubdtype(sim["mode_true"].dtype, np.integer)
    np.testing.assert_allclose(sim["t"], T * np.arange(1, n + 1), rtol=0, atol=1e-12)
    # Table 5: GPS noise (status 2) from 6 s on, healthy (1) before.
    assert np.all(sim["mode_true"][sim["t"] < 6.0 - 1e-9] == 1)
    assert np.all(sim["mode_true"][sim["t"] > 6.0 + 1e-9] == 2)
    np.testing.assert_array_equal(sim["pM"], np.tile([0.0, 0.0, -5.0], (n, 1)))
    # Readings are the truth plus noise of the scenario's standard deviation (0.1 m for position
    # while healthy; sqrt(2.2) m in x, y under GPS noise).
    healthy = sim["t"] < 6.0
    residual = sim["y"][:, :3] - sim["x_true"][:, :3]
    assert 0.08 < residual[healthy].std() < 0.12
    assert 1.0 < residual[~healthy, :2].std() < 2.0
    # The ideal observer holds the hover: within 0.3 m of the setpoint.
    assert np.abs(sim["x_true"][:, :3] - sim["pM"]).max() < 0.3


def test_simulate_is_reproducible_by_seed():
    a = copterhealth.simulate("paper", seed=11, overrides=SHORT)
    b = copterhealth.simulate("paper", seed=11, overrides=SHORT)
    c = copterhealth.simulate("paper", seed=12, overrides=SHORT)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert not np.array_equal(a["y"], c["y"])
    assert not np.array_equal(a["x_true"], c["x_true"])


def test_simulate_matches_the_cli_csv(medium_flight):
    sim, csv, _ = medium_flight
    columns = read_csv(csv)
    names = ["px", "py", "pz", "vx", "vy", "vz", "phi", "theta", "psi", "wphi", "wtheta", "wpsi"]
    np.testing.assert_array_equal(sim["t"], columns["t"])
    np.testing.assert_array_equal(sim["mode_true"], columns["mode_true"])
    np.testing.assert_array_equal(sim["x_true"], np.stack([columns[n] for n in names], 1))
    np.testing.assert_array_equal(sim["u"], np.stack([columns[n] for n in ("uz", "uphi", "utheta", "upsi")], 1))
    np.testing.assert_array_equal(sim["y"], np.stack([columns["y_" + n] for n in names], 1))
    np.testing.assert_array_equal(sim["pM"], np.stack([columns[n] for n in ("pM_x", "pM_y", "pM_z")], 1))


def test_simulate_with_an_estimator_in_the_loop_and_overrides_as_set_strings():
    a = copterhealth.simulate("paper", seed=2, observer="ekf", overrides=["duration=2", "estimator.policy=drop"])
    b = copterhealth.simulate("paper", seed=2, observer="ekf", overrides={"duration": 2, "estimator.policy": "drop"})
    assert a["t"].shape == (200,)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# ---------------------------------------------------------------------------------------------
# evaluate

@pytest.mark.parametrize("estimator", ["modified_imm", "ekf"])
def test_evaluate_gives_the_cli_evaluate_estimates(medium_flight, estimator):
    sim, csv, directory = medium_flight
    out = directory / ("eval-" + estimator)
    run_cli("evaluate", "--input", csv, "--estimator", estimator, "--out", out, "--no-figures")
    flight = read_csv(out / "flight.csv")
    names = ["px", "py", "pz", "vx", "vy", "vz", "phi", "theta", "psi", "wphi", "wtheta", "wpsi"]
    cli_x = np.stack([flight["est_" + n] for n in names], 1)
    cli_mu = np.stack([flight["mu_%d" % j] for j in range(1, 5)], 1)
    for result in (copterhealth.evaluate(sim, estimator=estimator),
                   copterhealth.evaluate(str(csv), estimator=estimator),
                   copterhealth.evaluate(csv, estimator=estimator)):  # a pathlib.Path too
        n = sim["t"].shape[0]
        assert result["x_est"].shape == (n, 12) and result["mu"].shape == (n, 4)
        assert result["mode_id"].shape == (n,) and result["H"].shape == (n,)
        assert result["H_threshold"].shape == (n,)
        assert np.issubdtype(result["mode_id"].dtype, np.integer)
        # flight.csv prints every number shortest round-trip exact: the same doubles.
        np.testing.assert_allclose(result["x_est"], cli_x, rtol=1e-15, atol=0)
        np.testing.assert_allclose(result["H"], flight["H"], rtol=1e-15, atol=0)
        np.testing.assert_array_equal(result["H_threshold"], flight["H_threshold"])
        np.testing.assert_array_equal(result["t"], flight["t"])
        if estimator == "ekf":  # no health statuses: empty cells in the CSV
            assert np.all(np.isnan(result["mu"])) and np.all(np.isnan(cli_mu))
            assert np.all(result["mode_id"] == -1) and np.all(np.isnan(flight["mode_id"]))
        else:
            np.testing.assert_allclose(result["mu"], cli_mu, rtol=1e-15, atol=0)
            np.testing.assert_array_equal(result["mode_id"], flight["mode_id"])
    if estimator == "modified_imm":
        # The modified IMM recognises the GPS noise (status 2) for most of 6-20 s.
        gps = (sim["t"] > 8.0) & (sim["t"] < 20.0)
        assert np.mean(result["mode_id"][gps] == 2) > 0.5
        assert np.all((result["H"] >= 0) & (result["H"] <= 1))


def test_evaluate_without_truth_or_mission_gives_the_same_estimates(medium_flight):
    sim = medium_flight[0]
    full = copterhealth.evaluate(sim)
    bare = copterhealth.evaluate({"t": sim["t"], "u": sim["u"], "y": sim["y"]})
    for key in full:
        np.testing.assert_array_equal(full[key], bare[key], err_msg=key)


def test_evaluate_takes_any_mapping_of_arrays_such_as_an_npz_file(medium_flight, tmp_path):
    sim = medium_flight[0]
    np.savez(tmp_path / "flight.npz", **sim)
    with np.load(tmp_path / "flight.npz") as archive:
        from_npz = copterhealth.evaluate(archive, estimator="ekf")
    direct = copterhealth.evaluate(sim, estimator="ekf")
    for key in direct:
        np.testing.assert_array_equal(from_npz[key], direct[key], err_msg=key)


def test_evaluate_takes_overrides_like_set(medium_flight):
    sim = medium_flight[0]
    discard = copterhealth.evaluate(sim)
    drop = copterhealth.evaluate(sim, overrides={"estimator.policy": "drop"})
    assert not np.array_equal(discard["x_est"], drop["x_est"])


def test_step_by_step_estimator_equals_batch_evaluate(medium_flight):
    sim = medium_flight[0]
    batch = copterhealth.evaluate(sim, estimator="modified_imm")
    online = copterhealth.Estimator("modified_imm")
    assert online.k == 0 and math.isnan(online.H) and online.mode_id == -1
    for i in range(sim["t"].shape[0]):
        x = online.step(sim["u"][i], sim["y"][i], t=sim["t"][i], pM=sim["pM"][i])
        np.testing.assert_array_equal(x, batch["x_est"][i])
        np.testing.assert_array_equal(online.mu, batch["mu"][i])
        assert online.mode_id == batch["mode_id"][i]
        assert online.H == batch["H"][i] and online.H_threshold == batch["H_threshold"][i]
    assert online.k == sim["t"].shape[0] and online.t == sim["t"][-1]
    assert online.P.shape == (12, 12) and np.allclose(online.P, online.P.T)
    # Default time k T and the scenario's mission point: the same, here.
    default = copterhealth.Estimator("ekf")
    batch_ekf = copterhealth.evaluate(sim, estimator="ekf")
    for i in range(50):
        default.step(list(sim["u"][i]), sim["y"][i])
        np.testing.assert_array_equal(default.x, batch_ekf["x_est"][i])
        assert default.H == batch_ekf["H"][i]
    assert math.isnan(default.mu[0]) and default.mode_id == -1


# ---------------------------------------------------------------------------------------------
# health_degree

def monte_carlo(weights, means, covs, center, eps, region, n, rng):
    component = rng.choice(len(weights), size=n, p=weights)
    points = np.empty((n, 3))
    for j in range(len(weights)):
        chosen = component == j
        points[chosen] = rng.multivariate_normal(means[j], covs[j], size=int(chosen.sum()))
    d = points - center
    inside = np.linalg.norm(d, axis=1) <= eps if region == "ball" else np.all(np.abs(d) <= eps, axis=1)
    return inside.mean()


@pytest.mark.parametrize("region", ["ball", "box"])
def test_health_degree_agrees_with_monte_carlo(region):
    rng = np.random.default_rng(20261215)
    weights = np.array([0.6, 0.3, 0.1])
    means = np.array([[0.05, -0.02, -5.01], [0.2, 0.1, -4.9], [-0.3, 0.25, -5.2]])
    a = rng.normal(size=(3, 3, 3)) * 0.08
    covs = np.einsum("jik,jlk->jil", a, a) + 0.002 * np.eye(3)  # correlated, positive definite
    center, eps = np.array([0.0, 0.0, -5.0]), 0.3
    H = copterhealth.health_degree(weights, means, covs, center, eps, region=region)
    n = 400_000
    p = monte_carlo(weights, means, covs, center, eps, region, n, rng)
    se = math.sqrt(p * (1 - p) / n)
    assert 0.05 < p < 0.95  # an informative case, not a saturated one
    assert abs(H - p) < 4 * se, (H, p, se)


def test_health_degree_of_a_diagonal_box_is_the_product_of_erfs():
    sigma = np.array([0.1, 0.2, 0.15])
    mean, center, eps = np.array([0.05, -0.1, 0.02]), np.zeros(3), 0.25
    expected = 1.0
    for m, s in zip(mean, sigma):
        expected *= 0.5 * (math.erf((eps - m) / (s * math.sqrt(2))) - math.erf((-eps - m) / (s * math.sqrt(2))))
    H = copterhealth.health_degree([1.0], [mean], [np.diag(sigma ** 2)], center, eps, region="box")
    assert abs(H - expected) < 1e-12


def test_health_degree_matches_the_cli(tmp_path):
    weights, means = [0.7, 0.3], [[0.1, 0.0, -5.0], [0.4, 0.1, -5.2]]
    covs = [np.diag([0.02, 0.03, 0.01]).tolist(), [[0.05, 0.01, 0.0], [0.01, 0.04, 0.0], [0.0, 0.0, 0.02]]]
    mixture = {"region": "ball", "eps": 0.3, "center": [0, 0, -5],
               "components": [{"weight": w, "mean": m, "cov": c} for w, m, c in zip(weights, means, covs)]}
    path = tmp_path / "mixture.json"
    path.write_text(json.dumps(mixture))
    cli = json.loads(run_cli("health-degree", "--input", path).stdout)["health_degree"]
    assert copterhealth.health_degree(weights, means, covs, [0, 0, -5], 0.3) == cli


# ---------------------------------------------------------------------------------------------
# Errors: the CLI's messages

def test_the_old_spelling_of_an_estimator_is_accepted_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match="'classic-imm' is the old spelling of 'classic_imm'"):
        old = copterhealth.simulate("paper", seed=3, observer="classic-imm", overrides=SHORT)
    new = copterhealth.simulate("paper", seed=3, observer="classic_imm", overrides=SHORT)
    for key in new:
        np.testing.assert_array_equal(old[key], new[key], err_msg=key)
    with pytest.warns(DeprecationWarning):
        copterhealth.Estimator("modified-imm")


def test_unknown_observer_and_estimator_have_the_cli_messages(tmp_path):
    with pytest.raises(copterhealth.InputError) as raised:
        copterhealth.simulate(observer="bogus", overrides=SHORT)
    assert str(raised.value) == cli_error("simulate", "--observer", "bogus", "--out", tmp_path / "x.csv")
    assert "bogus" in str(raised.value)
    with pytest.raises(ValueError) as raised:  # InputError is a ValueError
        copterhealth.evaluate({"t": [0.01], "u": [[0] * 4], "y": [[0] * 12]}, estimator="ideal")
    assert str(raised.value) == "--estimator: unknown estimator 'ideal'"


def test_bad_override_and_missing_scenario_have_the_cli_messages(tmp_path):
    with pytest.raises(copterhealth.InputError) as raised:
        copterhealth.simulate(overrides={"health.epz": 1})
    assert str(raised.value) == cli_error("simulate", "--set", "health.epz=1", "--out", tmp_path / "x.csv")
    assert "epz" in str(raised.value)
    missing = tmp_path / "no-such-scenario.yaml"
    with pytest.raises(copterhealth.InputError) as raised:
        copterhealth.simulate(scenario=missing)
    assert str(raised.value) == cli_error("simulate", "--scenario", missing, "--out", tmp_path / "x.csv")
    assert str(missing) in str(raised.value)


def test_bad_csv_row_names_file_line_and_column_like_the_cli(medium_flight, tmp_path):
    _, csv, _ = medium_flight
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[5].split(",")
    cells[header.index("uphi")] = ""
    lines[5] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines[:10]) + "\n")
    with pytest.raises(copterhealth.InputError) as raised:
        copterhealth.evaluate(bad)
    message = str(raised.value)
    assert message == cli_error("evaluate", "--input", bad, "--out", tmp_path / "out")
    assert message.startswith(f"{bad}:6: uphi: ")
    with pytest.raises(copterhealth.InputError) as raised:
        copterhealth.evaluate(tmp_path / "absent.csv")
    assert str(raised.value) == cli_error("evaluate", "--input", tmp_path / "absent.csv", "--out", tmp_path / "o")


def test_bad_arrays_name_the_key_and_row(medium_flight):
    sim = medium_flight[0]
    short = {key: value[:10].copy() for key, value in sim.items()}
    with pytest.raises(copterhealth.InputError, match=r"^data: u: missing$"):
        copterhealth.evaluate({"t": short["t"], "y": short["y"]})
    with pytest.raises(copterhealth.InputError, match=r"^data: y: expected shape \(10, 12\), got \(10, 3\)$"):
        copterhealth.evaluate({"t": short["t"], "u": short["u"], "y": short["y"][:, :3]})
    backwards = dict(short, t=short["t"].copy())
    backwards["t"][5] = backwards["t"][4]
    with pytest.raises(copterhealth.InputError, match=r"^data: t\[5\]: time does not increase"):
        copterhealth.evaluate(backwards)
    no_input = dict(short, u=short["u"].copy())
    no_input["u"][3, 2] = np.nan
    with pytest.raises(copterhealth.InputError, match=r"^data: u\[3\]: the applied input is missing"):
        copterhealth.evaluate(no_input)
    bad_mode = dict(short, mode_true=short["mode_true"].copy())
    bad_mode["mode_true"][7] = 5
    with pytest.raises(copterhealth.InputError, match=r"^data: mode_true\[7\]: expected 1, 2, 3 or 4$"):
        copterhealth.evaluate(bad_mode)
    online = copterhealth.Estimator()
    with pytest.raises(copterhealth.InputError, match=r"^Estimator.step: y: expected shape \(12,\), got \(11,\)$"):
        online.step(short["u"][0], short["y"][0][:11])
    assert online.k == 0  # a refused step changes nothing


def test_bad_mixture_names_the_field_like_the_cli(tmp_path):
    covs = [np.eye(3) * 0.01, [[0.01, 0.002, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]]
    with pytest.raises(copterhealth.InputError) as raised:
        copterhealth.health_degree([0.5, 0.5], [[0, 0, 0], [0, 0, 0]], covs, [0, 0, 0], 0.3)
    mixture = {"eps": 0.3, "center": [0, 0, 0],
               "components": [{"weight": 0.5, "mean": [0, 0, 0], "cov": np.asarray(c).tolist()} for c in covs]}
    path = tmp_path / "mixture.json"
    path.write_text(json.dumps(mixture))
    cli = cli_error("health-degree", "--input", path)
    assert str(raised.value) == "health_degree: " + cli[len(str(path)) + 2:]
    assert "components[1].cov: not symmetric" in str(raised.value)
    with pytest.raises(copterhealth.InputError, match=r"^health_degree: components: weights sum to 0.9, not 1"):
        copterhealth.health_degree([0.5, 0.4], [[0, 0, 0], [0, 0, 0]], [np.eye(3)] * 2, [0, 0, 0], 0.3)
    with pytest.raises(copterhealth.InputError, match=r"^health_degree: eps: must be positive"):
        copterhealth.health_degree([1.0], [[0, 0, 0]], [np.eye(3)], [0, 0, 0], -0.3)
    with pytest.raises(copterhealth.InputError, match=r'^health_degree: region: expected "ball" or "box"$'):
        copterhealth.health_degree([1.0], [[0, 0, 0]], [np.eye(3)], [0, 0, 0], 0.3, region="sphere")
    with pytest.raises(copterhealth.InputError, match=r"^health_degree: covs: expected shape \(1, 3, 3\)"):
        copterhealth.health_degree([1.0], [[0, 0, 0]], [np.eye(2)], [0, 0, 0], 0.3)


def test_evaluating_a_ulog_without_the_needed_topics_is_refused(tmp_path):
    path = tmp_path / "flight.ulg"
    path.write_bytes(ulog_bytes([]))
    with pytest.raises(copterhealth.InputError):
        copterhealth.evaluate(path)


# ---------------------------------------------------------------------------------------------
# read_ulog

def message(kind, payload):
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def ulog_bytes(samples, second_instance=()):
    """A ULog (format version 1) with topic `pos` {uint64 timestamp; float x; int16[2] a; bool ok}
    as instance 0 (msg_id 0) and instance 1 (msg_id 1)."""
    data = b"\x55\x4c\x6f\x67\x01\x12\x35\x01" + struct.pack("<Q", 1_000_000)
    data += message("B", bytes(40))
    data += message("F", b"pos:uint64_t timestamp;float x;int16_t[2] a;bool ok;")
    data += message("A", struct.pack("<BH", 0, 0) + b"pos")
    data += message("A", struct.pack("<BH", 1, 1) + b"pos")
    for msg_id, rows in ((0, samples), (1, second_instance)):
        for timestamp, x, a0, a1, ok in rows:
            data += message("D", struct.pack("<H", msg_id) + struct.pack("<Qfhh?", timestamp, x, a0, a1, ok))
    return data


def test_read_ulog_gives_structured_arrays_of_every_topic(tmp_path):
    samples = [(1_000_100, 0.5, -3, 7, True), (1_000_200, -1.25, 32000, -32000, False),
               (2**60 + 1, 3.0e-3, 0, 1, True)]
    path = tmp_path / "synthetic.ulg"
    path.write_bytes(ulog_bytes(samples, [(1_000_150, 9.0, 1, 2, False)]))
    topics = copterhealth.read_ulog(path)
    assert set(topics) == {"pos", "pos[1]"}
    pos = topics["pos"]
    assert pos.dtype.names == ("timestamp", "x", "a[0]", "a[1]", "ok")
    assert pos.dtype["timestamp"] == np.uint64 and pos.dtype["x"] == np.float32
    assert pos.dtype["a[0]"] == np.int16 and pos.dtype["ok"] == np.bool_
    assert pos.shape == (3,)
    assert pos["timestamp"].tolist() == [1_000_100, 1_000_200, 2**60 + 1]  # exact beyond 2**53
    assert pos["x"].tolist() == [np.float32(s[1]) for s in samples]
    assert pos["a[0]"].tolist() == [-3, 32000, 0] and pos["a[1]"].tolist() == [7, -32000, 1]
    assert pos["ok"].tolist() == [True, False, True]
    assert topics["pos[1]"]["x"].tolist() == [9.0]


def test_read_ulog_refusals_name_the_file(tmp_path):
    path = tmp_path / "not-a-log.ulg"
    path.write_bytes(b"this is not a ULog file at all")
    with pytest.raises(copterhealth.InputError, match="not-a-log.ulg"):
        copterhealth.read_ulog(path)
    with pytest.raises(copterhealth.InputError, match="absent.ulg"):
        copterhealth.read_ulog(tmp_path / "absent.ulg")


def test_read_ulog_on_the_fuzzer_regression_files():
    files = sorted((ROOT / "tests" / "data" / "ulog" / "crashes").glob("*.ulg"))
    assert len(files) == 3
    for path in files:
        try:
            topics = copterhealth.read_ulog(path)
        except copterhealth.InputError as error:
            assert path.name in str(error)
        else:
            assert all(isinstance(array, np.ndarray) for array in topics.values())


@pytest.mark.skipif(not (SHARED_LOGS / "px4_fmuv3_quad_mission_rtl.ulg").exists(),
                    reason="shared flight logs not beside the source tree")
def test_read_ulog_of_a_real_flight_matches_ulog_dump(tmp_path):
    path = SHARED_LOGS / "px4_fmuv3_quad_mission_rtl.ulg"
    topics = copterhealth.read_ulog(path)
    sensors = topics["sensor_combined"]
    out = tmp_path / "sensor_combined.csv"
    run_cli("ulog", "dump", path, "--topic", "sensor_combined", "--out", out)
    dump = read_csv(out)
    assert list(sensors.dtype.names) == list(dump)
    for name in sensors.dtype.names:
        np.testing.assert_array_equal(sensors[name].astype(np.float64), dump[name], err_msg=name)
    assert np.all(np.diff(sensors["timestamp"].astype(np.int64)) > 0)


@pytest.mark.skipif(not (SHARED_LOGS / "px4_fmuv3_quad_mission_rtl.ulg").exists(),
                    reason="shared flight logs not beside the source tree")
def test_evaluate_of_a_real_ulog_matches_the_cli(tmp_path):
    path = SHARED_LOGS / "px4_fmuv3_quad_mission_rtl.ulg"
    result = copterhealth.evaluate(path)
    run_cli("evaluate", "--input", path, "--no-figures", "--out", tmp_path / "eval")
    cli = read_csv(tmp_path / "eval" / "flight.csv")
    n = len(cli["t"])
    assert result["x_est"].shape == (n, 12) and result["mu"].shape == (n, 4)
    np.testing.assert_allclose(result["t"], cli["t"], rtol=1e-12)
    for axis, name in enumerate(["est_px", "est_py", "est_pz"]):
        np.testing.assert_allclose(result["x_est"][:, axis], cli[name], rtol=1e-9, atol=1e-9)
    for j in range(4):
        np.testing.assert_allclose(result["mu"][:, j], cli["mu_%d" % (j + 1)], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(result["mode_id"], cli["mode_id"])
    np.testing.assert_allclose(result["H"], cli["H"], rtol=1e-9, atol=1e-12)
    # The rest of flight.csv and summary.json.
    for axis, name in enumerate("xyz"):
        np.testing.assert_allclose(result["pM"][:, axis], cli["pM_" + name], rtol=1e-12)
        np.testing.assert_allclose(result["position_std"][:, axis], cli["std_p" + name], rtol=1e-9)
        np.testing.assert_allclose(result["px4_position"][:, axis], cli["px4_" + name], rtol=1e-12)
    assert list(result["pM_source"]) == list(cli["pM_source"])
    for k, name in enumerate(result["test_ratio_names"]):
        np.testing.assert_allclose(result["test_ratio"][:, k], cli["test_ratio_" + name], rtol=1e-9, atol=1e-15)
    y_columns = ["y_gps_n", "y_gps_e", "y_gps_d", "y_gps_vn", "y_gps_ve", "y_gps_vd", "y_baro_d", "y_heading",
                 "y_range_d", "y_mag_strength", "y_gps_accuracy", "y_gps_report", "y_baro_report", "y_mag_report"]
    for k, name in enumerate(y_columns):
        np.testing.assert_allclose(result["y"][:, k], cli[name], rtol=1e-12, err_msg=name)
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    for key in ("steps", "time_fraction_recognised", "mean_H", "notes", "settings", "input", "estimator"):
        assert result["summary"][key] == summary[key], key


@pytest.mark.skipif(not (SHARED_LOGS / "ardupilot_copter_log171_compass_ekf_crash.bin").exists(),
                    reason="shared flight logs not beside the source tree")
def test_evaluate_of_a_dataflash_log_with_its_compass_and_settings_matches_the_cli(tmp_path):
    path = SHARED_LOGS / "ardupilot_copter_log171_compass_ekf_crash.bin"
    result = copterhealth.evaluate(path, "classic_imm", compass="MAG3", overrides={"health.eps": 5})
    run_cli("evaluate", "--input", path, "--estimator", "classic_imm", "--compass", "MAG3",
            "--set", "health.eps=5", "--no-figures", "--out", tmp_path / "eval")
    cli = read_csv(tmp_path / "eval" / "flight.csv")
    np.testing.assert_array_equal(result["t"], cli["t"])
    np.testing.assert_array_equal(result["mode_id"], cli["mode_id"])
    np.testing.assert_allclose(result["H"], cli["H"], rtol=1e-9, atol=1e-12)
    # The third compass is the faulty one: some compass anomaly is recognised.
    assert (result["mode_id"] == 4).any()


def test_evaluating_a_log_refuses_a_scenario_and_csv_only_estimators(tmp_path):
    path = tmp_path / "flight.ulg"
    path.write_bytes(b"ULog\x01\x12\x35")
    with pytest.raises(copterhealth.InputError, match="estimator"):
        copterhealth.evaluate(path, "ekf")
    with pytest.raises(copterhealth.InputError, match="scenario"):
        copterhealth.evaluate(path, scenario="paper")


# ---------------------------------------------------------------------------------------------
# docs/python.md

def test_the_worked_example_of_docs_python_md_runs_as_written(tmp_path):
    text = (ROOT / "docs" / "python.md").read_text()
    block = text.split("## Worked example")[1].split("```python\n")[1].split("```")[0]
    environment = dict(os.environ, PYTHONPATH=str(BUILD / "python"), MPLBACKEND="Agg")
    completed = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, env=environment,
                               capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    assert "recognises the GPS noise" in completed.stdout and "mean H" in completed.stdout
    figure = (tmp_path / "health_degree.png").read_bytes()
    assert figure.startswith(b"\x89PNG\r\n\x1a\n") and len(figure) > 20000


def test_the_linear_imm_example_of_docs_python_md_matches_the_cli(tmp_path):
    text = (ROOT / "docs" / "python.md").read_text()
    block = text.split("## Your own model")[1].split("```python\n")[1].split("```")[0]
    environment = dict(os.environ, PYTHONPATH=str(BUILD / "python"), COPTERHEALTH_CLI=str(CLI))
    completed = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, env=environment,
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    difference = float(completed.stdout.split("largest difference from copterhealth imm:")[1])
    assert difference <= 1e-12, completed.stdout


def linear_imm_of(model_path, variant):
    model = json.loads(model_path.read_text())
    modes = [{key: np.array(value) for key, value in mode.items()} for mode in model["modes"]]
    return copterhealth.LinearImm(modes, np.array(model["transition"]), np.array(model["mu0"]),
                                  np.array(model["x0"]), np.array(model["P0"]), variant=variant)


@pytest.mark.parametrize("variant", ["classic", "modified"])
@pytest.mark.parametrize("case", ["cv1d-two-process-noises", "sensors3d-four-modes-missing", "turn2d-three-modes"])
def test_linear_imm_steps_as_the_imm_verb(tmp_path, case, variant):
    data = ROOT / "tests" / "data" / "imm" / case
    run_cli("imm", "--model", data / "model.json", "--measurements", data / "z.csv", "--variant", variant,
            "--out", tmp_path / "est.csv")
    expected = read_csv(tmp_path / "est.csv")
    readings = read_csv(data / "z.csv")
    imm = linear_imm_of(data / "model.json", variant)
    r, n = imm.mu.size, imm.x.size
    m = len(readings) - 1
    for row in range(len(readings["k"])):
        imm.predict()
        assert imm.mode_x.shape == (r, n) and imm.mode_P.shape == (r, n, n)
        imm.update(np.array([readings[f"z{i}"][row] for i in range(m)]))
        got = np.concatenate([imm.mu, imm.x, np.diag(imm.P)])
        want = np.array([expected[f"mu_{j}"][row] for j in range(r)] + [expected[f"x_{i}"][row] for i in range(n)] +
                        [expected[f"Pdiag_{i}"][row] for i in range(n)])
        assert np.abs(got - want).max() <= 1e-12, (case, row)
    np.testing.assert_allclose(imm.mode_x.T @ imm.mu, imm.x, atol=1e-12)  # the fused mean (Table 2 step 4.1)
    assert abs(imm.transition.sum(axis=1) - 1).max() < 1e-12


def test_linear_imm_refuses_what_model_json_refuses():
    one = {"F": [[1.0]], "H": [[1.0]], "Q": [[1.0]], "R": [[1.0]]}
    with pytest.raises(copterhealth.InputError, match=r"modes\[0\]\.Q: not positive semi-definite"):
        copterhealth.LinearImm([dict(one, Q=[[-1.0]])], [[1.0]], [1.0], [0.0], [[1.0]])
    with pytest.raises(copterhealth.InputError, match=r"modes\[0\]\.R: missing"):
        copterhealth.LinearImm([{"F": [[1.0]], "H": [[1.0]], "Q": [[1.0]]}], [[1.0]], [1.0], [0.0], [[1.0]])
    with pytest.raises(copterhealth.InputError, match="transition"):
        copterhealth.LinearImm([one, one], [[0.5, 0.6], [0.5, 0.5]], [0.5, 0.5], [0.0], [[1.0]])
    with pytest.raises(copterhealth.InputError, match="variant"):
        copterhealth.LinearImm([one], [[1.0]], [1.0], [0.0], [[1.0]], variant="fancy")
    imm = copterhealth.LinearImm([one], [[1.0]], [1.0], [0.0], [[1.0]])
    with pytest.raises(RuntimeError, match="predict"):
        imm.update(np.array([1.0]))
    imm.predict()
    with pytest.raises(copterhealth.InputError, match="z"):
        imm.update(np.array([1.0, 2.0]))


@pytest.mark.skipif(not (SHARED_LOGS / "px4_fmuv3_quad_mission_rtl.ulg").exists(),
                    reason="shared flight logs not beside the source tree")
def test_inject_and_score_match_the_cli(tmp_path):
    path = SHARED_LOGS / "px4_fmuv3_quad_mission_rtl.ulg"
    spec = "baro.drift:offset=5,start=15,duration=12"
    labels = copterhealth.inject(path, tmp_path / "py.ulg", [spec], seed=3)
    run_cli("inject", "--input", path, "--fault", spec, "--seed", 3, "--out", tmp_path / "cli.ulg")
    assert (tmp_path / "py.ulg").read_bytes() == (tmp_path / "cli.ulg").read_bytes()
    assert labels["faults"][0]["expected_mode"] == 3 and labels["seed"] == 3
    assert labels == json.loads((tmp_path / "py.labels.json").read_text())
    run_cli("evaluate", "--input", tmp_path / "py.ulg", "--no-figures", "--out", tmp_path / "eval")
    scores = copterhealth.score(tmp_path / "py.labels.json", tmp_path / "eval" / "flight.csv")
    run_cli("score", "--labels", tmp_path / "py.labels.json", "--flight", tmp_path / "eval" / "flight.csv",
            "--json", tmp_path / "scores.json")
    assert scores == json.loads((tmp_path / "scores.json").read_text())
    assert scores["cases"][0]["detected"] is True
    assert scores["error_window_s"] == 10.0
    assert copterhealth.score(tmp_path / "py.labels.json", tmp_path / "eval" / "flight.csv",
                              error_window=4.0)["error_window_s"] == 4.0
    with pytest.raises(copterhealth.InputError, match="error_window"):
        copterhealth.score(tmp_path / "py.labels.json", tmp_path / "eval" / "flight.csv", error_window=0.0)
    with pytest.raises(copterhealth.InputError, match="unknown sensor"):
        copterhealth.inject(path, tmp_path / "bad.ulg", ["lidar.noise:std=1,start=1"])
    assert not (tmp_path / "bad.ulg").exists()


def test_the_pip_package_has_the_cmake_projects_version():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11
    with open(ROOT / "pyproject.toml", "rb") as handle:
        project = tomllib.load(handle)["project"]
    assert project["version"] == copterhealth.__version__


@pytest.mark.skipif(not (SHARED_LOGS / "px4_auavx21_bench_fmtv0.ulg").exists(),
                    reason="shared flight logs not beside the source tree")
def test_read_ulog_info_agrees_with_pyulog():
    # The shared logs' pyulog outputs (ulog_info, ulog_messages) are the independent reference.
    stem = SHARED_LOGS / "px4_auavx21_bench_fmtv0"
    meta = copterhealth.read_ulog_info(str(stem) + ".ulg")
    lines = (SHARED_LOGS / "px4_auavx21_bench_fmtv0.pyulog_info.txt").read_text().splitlines()
    start = lines.index("Info Messages:") + 1
    expected = {}
    for line in lines[start:]:
        if not line.startswith(" "):
            break
        key, _, value = line.strip().partition(": ")
        expected[key] = value
    assert {k: str(v) for k, v in meta["info"].items() if k in expected} == expected
    assert set(expected) <= set(meta["info"])
    assert len(meta["dropouts"]) == 4  # "Dropouts: count: 4"
    assert sum(d for _, d in meta["dropouts"]) in range(95, 125)  # "total duration: 0.1 s"
    def hms(us):
        s = us // 1000000
        return "%d:%02d:%02d" % (s // 3600, s // 60 % 60, s % 60)
    ours = ["%s %s: %s" % (hms(t), level, text) for t, level, text, tag in meta["messages"] if tag is None]
    assert ours == (SHARED_LOGS / "px4_auavx21_bench_fmtv0.pyulog_messages.txt").read_text().splitlines()
    assert isinstance(meta["parameters"], dict) and meta["parameters"]


@pytest.mark.skipif(not (SHARED_LOGS / "ardupilot_copter_log171_compass_ekf_crash.bin").exists(),
                    reason="shared flight logs not beside the source tree")
def test_read_dataflash_counts_every_message_as_topics_md_does():
    # TOPICS.md's table for the log (its own reader) is the reference: samples and first time.
    logs = copterhealth.read_dataflash(SHARED_LOGS / "ardupilot_copter_log171_compass_ekf_crash.bin")
    text = (SHARED_LOGS / "TOPICS.md").read_text().split("## ardupilot_copter_log171_compass_ekf_crash.bin")[1]
    rows = [line.split("|")[1:-1] for line in text.splitlines() if line.startswith("| ") and "---" not in line]
    checked = 0
    for name, samples, first, *_rest in (r for r in rows if r[0].strip() != "message"):
        name = name.strip()
        if name in ("MSG", "PARM", "FMT"):  # text, the parameters, the formats
            continue
        assert len(logs[name]) == int(samples), name
        if first.strip():
            assert logs[name]["TimeMS"][0] / 1000.0 == pytest.approx(float(first), abs=1e-3), name
        checked += 1
    assert checked > 25
    assert logs["PARM"]["COMPASS_DEC"] == 0.0  # "Declination: COMPASS_DEC (0 in this log)"
