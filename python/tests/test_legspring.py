"""The Python package against the CLI on data/sample: the same tables, errors that name the file,
settings that take effect. Needs the `legspring` binary of the same checkout (LEGSPRING_BIN, or
target/release/legspring) to compare with."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import legspring

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "data" / "sample"
TRIAL = SAMPLE / "S01" / "S01_1.2_1.tsv.gz"
TABLES = ["profiles", "stances", "conditions", "subjects", "summary"]


def cli() -> str:
    b = os.environ.get("LEGSPRING_BIN") or str(
        Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "legspring"
    )
    if not Path(b).exists():
        pytest.fail(f"no legspring binary at {b}: build it (cargo build --release) or set LEGSPRING_BIN")
    return b


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """data/sample run once by the CLI and once from Python."""
    d = tmp_path_factory.mktemp("runs")
    subprocess.run([cli(), "run", str(SAMPLE), "--out", str(d / "cli"), "--jobs", "2"], check=True, capture_output=True)
    res = legspring.run(SAMPLE, d / "py", jobs=2)
    return d / "cli", res


def test_run_writes_the_clis_tables_byte_for_byte(runs):
    out_cli, res = runs
    assert res.exit_code == 0 and res.failures == []
    for t in TABLES:
        assert (out_cli / f"{t}.csv").read_bytes() == (res.out / f"{t}.csv").read_bytes(), t
    # The DataFrames are those tables, labels kept as text (condition "1.2" stays "1.2").
    # Empty labels stay "" and true/false columns with empty cells are nullable booleans.
    cli_stances = pd.read_csv(out_cli / "stances.csv", dtype={"subject": str, "condition": str, "trial": str, "group": str})
    cli_stances["group"] = cli_stances["group"].fillna("").astype(str)
    cli_stances["outlier"] = cli_stances["outlier"].map(lambda v: pd.NA if pd.isna(v) else str(v).lower() == "true").astype("boolean")
    pd.testing.assert_frame_equal(res.stances, cli_stances)
    assert set(res.stances["condition"]) == {"1.2", "3.6", "preferred"}
    assert res.run["counts"]["trials"] == 12 and res.run["counts"]["failed"] == 0
    assert len(res.subjects) > 0 and len(res.conditions) > 0 and len(res.profiles) > 0


def test_a_trial_loads_as_arrays_with_units_and_analyses_like_the_run(runs):
    _, res = runs
    tr = legspring.load_trial(TRIAL)
    n = len(tr.time_s)
    assert tr.force_n.shape == (n, 3) and tr.com_m.shape == (n, 3) and tr.leg_length_m.shape == (n,)
    assert tr.rate_hz == 1000.0 and np.isclose(tr.time_s[1] - tr.time_s[0], 1e-3)
    # Quiet standing at the start: the vertical force there is the body weight.
    q0, q1 = tr.quiet_s
    i0, i1 = int(q0 * tr.rate_hz), int(q1 * tr.rate_hz)
    assert np.isclose(tr.force_n[i0:i1, 2].mean(), tr.body_weight_n, rtol=1e-9)
    assert tr.body_weight_source == "quiet_standing" and tr.l_init_source == "quiet_standing"
    assert np.isclose(tr.body_mass_kg, tr.body_weight_n / tr.gravity_m_s2)
    info = legspring.inspect(TRIAL)
    assert np.isclose(info["body_weight_n"], tr.body_weight_n) and info["marker_set"]["preset"] == "thesis17"
    stances = legspring.analyse(tr)
    rows = res.stances[(res.stances.subject == "S01") & (res.stances.condition == "1.2")]
    assert len(stances) == len(rows)
    accepted = [s for s in stances if s.rejected is None]
    assert len(accepted) == int(rows["rejected_reason"].isna().sum())
    assert [s.rejected for s in stances if s.rejected] == list(rows["rejected_reason"].dropna())
    peaks = np.array([s.metrics["peak_force_bw"] for s in accepted])
    assert np.allclose(peaks, rows[rows["rejected_reason"].isna()]["peak_force_bw"].to_numpy(), rtol=1e-12)
    prof = legspring.profiles_frame(stances)
    assert len(prof) == 100 * len(accepted) and {"leg_length_linit", "force_bw", "stiffness_dimless"} <= set(prof)


def test_settings_are_applied():
    tr = legspring.load_trial(TRIAL)
    default = legspring.analyse(tr)
    pairwise = legspring.analyse(tr, {"estimate.method": "pairwise"})
    k0 = default[2].profile["stiffness_dimless"]
    k1 = pairwise[2].profile["stiffness_dimless"]
    assert not np.allclose(np.nan_to_num(k0), np.nan_to_num(k1))
    # Keyword form: section__key.
    low = legspring.load_trial(TRIAL, ingest__mass_tolerance=0.5)
    assert low.body_weight_n == tr.body_weight_n
    with pytest.raises(legspring.LegspringError, match="estimate.cutoff_hz"):
        legspring.load_trial(TRIAL, {"estimate.cutoff_hz": -3.0})
    with pytest.raises(legspring.LegspringError, match="invalid settings"):
        legspring.load_trial(TRIAL, {"ingest.no_such_key": 1})


def test_a_bad_file_raises_with_its_name_and_a_bad_trial_in_a_run_is_a_failure(tmp_path):
    bad = tmp_path / "S02" / "S02_1.2_1.tsv"
    bad.parent.mkdir()
    (tmp_path / "S02" / "S02_1.2_1_f_1.tsv").write_text("NO_OF_SAMPLES\t10\nFREQUENCY\tfast\n")
    bad.write_text("NO_OF_FRAMES\t2\n")
    with pytest.raises(legspring.LegspringError) as e:
        legspring.load_trial(bad)
    assert "S02_1.2_1" in str(e.value) and "FREQUENCY" in str(e.value)
    good = tmp_path / "S01"
    good.mkdir()
    for f in (SAMPLE / "S01").glob("S01_1.2_1*"):
        shutil.copy(f, good / f.name)
    res = legspring.run(tmp_path, tmp_path / "out", jobs=1)
    assert res.exit_code == 1
    assert [f["trial"] for f in res.failures] == ["S02/1.2/1"]
    assert set(res.stances["subject"]) == {"S01"}
    with pytest.raises(legspring.LegspringError, match="no such file"):
        legspring.run(tmp_path / "missing", tmp_path / "out2")


def test_errors_cross_process_boundaries_and_jobs_take_joblibs_counts(tmp_path):
    import pickle

    with pytest.raises(legspring.InputError) as e:
        legspring.load_trial(tmp_path / "missing.c3d")
    again = pickle.loads(pickle.dumps(e.value))
    assert type(again) is legspring.InputError and str(again) == str(e.value)
    assert isinstance(again, legspring.LegspringError) and isinstance(again, ValueError)
    for kind in (legspring.LegspringError, legspring.InputError, legspring.SettingError, legspring.NoStancesError):
        assert kind.__module__ == "legspring"
    with pytest.raises(legspring.SettingError, match="estimate.cutoff_hz"):
        legspring.load_trial(TRIAL, {"estimate.cutoff_hz": -1.0})
    cmj = ROOT / "crates" / "ingest" / "tests" / "data" / "biomdp" / "kistler_CMJ_1plate.c3d"
    with pytest.raises(legspring.InputError, match="no marker data"):
        legspring.analyse(cmj)
    with pytest.raises(legspring.NoStancesError, match="not hopping"):
        legspring.analyse(cmj, {"ingest.com": "force", "ingest.l_init_m": 1.0})
    good = tmp_path / "S01"
    good.mkdir()
    for f in (SAMPLE / "S01").glob("S01_1.2_1*"):
        shutil.copy(f, good / f.name)
    for jobs in (-1, -2):
        res = legspring.run(tmp_path, tmp_path / f"out{jobs}", jobs=jobs)
        assert res.exit_code == 0
    for jobs in (0, 100000):
        with pytest.raises(legspring.LegspringError, match="jobs"):
            legspring.run(tmp_path, tmp_path / "out0", jobs=jobs)


def test_stats_returns_the_clis_numbers_as_arrays_and_frames(runs):
    cli_out, res = runs
    s = legspring.stats(res.out, "anova1rm")
    o = json.loads(subprocess.run([cli(), "stats", str(cli_out), "--test", "anova1rm", "--json"], check=True, capture_output=True).stdout)
    assert s.z.dtype == np.float64 and np.array_equal(s.z, np.asarray(o["z"]))
    assert s.zstar == o["zstar"] and s.df == tuple(o["df"]) and s.h0reject
    assert list(s.clusters.columns) == ["start_node", "end_node", "sign", "extent_nodes", "mass", "p"]
    assert len(s.clusters) == len(o["clusters"]) >= 1
    assert len(s.post_hoc) == 3 and all(p.test == "ttest_paired" for p in s.post_hoc)
    assert s.pct_stance[0] == pytest.approx(100.0 * s.first_node / 99)
    p = legspring.stats(res.out, "ttest_paired", quantity="rest_length_linit", conditions=["3.6", "1.2"], nonparametric=True, permutations="all")
    assert p.permutations == 8 and set(p.effect) == {"mean_difference", "cohen_d", "band_lower", "band_upper"}
    with pytest.raises(legspring.LegspringError, match="two conditions"):
        legspring.stats(res.out, "ttest_paired")


def test_frames_have_no_label_or_boolean_traps_and_the_api_takes_paths_and_keywords(runs, tmp_path):
    _, res = runs
    st = res.stances
    assert not st["group"].isna().any() and (st["group"] == "").any(), "unsplit conditions have group ''"
    assert str(st["outlier"].dtype) == "boolean"
    assert st.groupby(["condition", "group"]).ngroups == len(st[["condition", "group"]].drop_duplicates())
    assert set(st["condition"]) == set(res.subjects["condition"])
    stances = legspring.analyse(TRIAL)
    assert any(s.rejected is None for s in stances)
    assert len(repr(legspring.load_trial(TRIAL))) < 300
    r = legspring.run(SAMPLE, tmp_path / "kw", jobs=2, report__figures="none")
    assert r.run["settings"]["report"]["figures"] == "none"
