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


@pytest.fixture(scope="module")
def cohort(tmp_path_factory):
    """A simulated cohort large enough that a one-thread run takes seconds (90 trials of 20 s)."""
    d = tmp_path_factory.mktemp("cohort") / "cohort"
    subprocess.run([cli(), "simulate", "--out", str(d), "--subjects", "6", "--trials", "3", "--seconds", "20", "--seed", "7"], check=True, capture_output=True)
    return d


def test_the_run_logs_to_python_logging_and_calls_progress(tmp_path, caplog):
    import logging

    seen = []
    with caplog.at_level(logging.INFO, logger="legspring"):
        res = legspring.run(SAMPLE, tmp_path / "out", jobs=2, progress=lambda done, total, line: seen.append((done, total, line)))
    assert res.exit_code == 0
    assert sorted(d for d, _, _ in seen) == list(range(1, 13)) and {t for _, t, _ in seen} == {12}
    assert all(" stances, " in line for _, _, line in seen)
    records = [r for r in caplog.records if r.name == "legspring"]
    messages = [r.getMessage() for r in records]
    assert messages[0].startswith("12 trials from manifest "), messages[:3]
    assert "12 trials (12 analysed, 0 unchanged), 0 failed" in messages[-1], messages[-1]
    assert sum(" stances, " in m for m in messages) == 12
    # A failed trial is a warning the default logging level shows.
    bad = tmp_path / "bad"
    (bad / "S09").mkdir(parents=True)
    (bad / "S09" / "S09_1.2_1.tsv").write_text("NO_OF_FRAMES\t2\n")
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="legspring"):
        legspring.run(bad, tmp_path / "bad_out", jobs=1, progress=False)
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("1 trial(s) failed" in m for m in warnings) and any("S09/1.2/1" in m for m in warnings), warnings
    # An exception in the callback stops the run and is raised.
    with pytest.raises(ZeroDivisionError):
        legspring.run(SAMPLE, tmp_path / "cb", jobs=1, progress=lambda d, t, l: 1 / 0)


@pytest.fixture
def python_handles_ctrl_c():
    """Python's own SIGINT handler, as in an interactive session: a process started with SIGINT
    ignored (a background job of a shell script) never installs it, and then
    `_thread.interrupt_main` is ignored too."""
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_ctrl_c_stops_a_run_within_a_second_and_keeps_the_cache(cohort, tmp_path, python_handles_ctrl_c):
    import _thread
    import threading
    import time

    out = tmp_path / "out"
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        _thread.interrupt_main()

    timer = threading.Timer(1.0, interrupt)
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        legspring.run(cohort, out, jobs=1)
    raised = time.monotonic()
    timer.cancel()
    assert sent, f"the run ended in {raised - started:.1f} s, before the interrupt: make the cohort larger"
    assert raised - sent[0] < 1.0, f"KeyboardInterrupt {raised - sent[0]:.2f} s after Ctrl-C"
    cached = list((out / "cache").rglob("*.msgpack"))
    assert 0 < len(cached) < 90, len(cached)
    assert not (out / "run.json").exists()
    # A new run reuses what was finished.
    res = legspring.run(cohort, out, jobs=2)
    assert res.run["counts"]["unchanged_cached"] == len(cached) and res.run["counts"]["trials"] == 90


def test_settings_are_listed_with_units_ranges_and_meanings_and_errors_speak_python():
    s = legspring.settings()
    cli_docs = json.loads(subprocess.run([cli(), "settings", "--explain", "--json"], check=True, capture_output=True).stdout)
    assert list(s.index) == [d["key"] for d in cli_docs]
    c = s.loc["estimate.cutoff_hz"]
    assert c["default"] == 25.0 and (c["min"], c["max"]) == (0.5, 200.0) and c["unit"].startswith("Hz")
    assert c["keyword"] == "estimate__cutoff_hz" and "Cut-off" in c["meaning"]
    m = s.loc["ingest.body_mass_kg"]
    assert m["optional"] and m["default"] is None and m["unit"] == "kg"
    assert "pairwise" in s.loc["estimate.method"]["choices"]
    assert s["meaning"].str.len().min() > 0
    # A setting's range as listed is the one enforced.
    with pytest.raises(legspring.SettingError, match=r"from 0\.5 to 200 Hz"):
        legspring.load_trial(TRIAL, estimate__cutoff_hz=201.0)
    # Messages name the Python spellings, not the CLI's.
    with pytest.raises(legspring.LegspringError) as e:
        legspring.load_trial(TRIAL, estimate__no_such_setting=1)
    assert "legspring.settings()" in str(e.value) and "`legspring settings`" not in str(e.value)


def _trc_mot(d: Path):
    """A simulated TRC + MOT trial (Y up, markers in mm) and its arrays as numpy reads them."""
    subprocess.run([cli(), "simulate", "--out", str(d), "--subjects", "1", "--conditions", "2.2", "--trials", "1", "--seconds", "12", "--format", "trc-mot", "--seed", "3"], check=True, capture_output=True)
    trc = d / "S01" / "S01_2.2_1.trc"
    names = [n for n in trc.read_text().splitlines()[3].split("\t")[2:] if n]
    markers = np.loadtxt(trc, skiprows=6, ndmin=2)
    mot = np.loadtxt(d / "S01" / "S01_2.2_1.mot", skiprows=6, ndmin=2)
    rate = 1.0 / np.median(np.diff(mot[:, 0]))
    positions = {n: markers[:, 2 + 3 * k : 5 + 3 * k] / 1000.0 for k, n in enumerate(names)}
    return trc, mot, rate, positions


def test_a_trial_from_arrays_is_the_trial_read_from_its_files(tmp_path):
    trc, mot, rate, positions = _trc_mot(tmp_path / "sim")
    from_files = legspring.load_trial(trc)
    arrays = legspring.Trial.from_arrays(
        force_n=mot[:, 1:4], cop_m=mot[:, 4:7], free_moment_nm=mot[:, 7:10], rate_hz=rate,
        markers=positions, marker_rate_hz=1000.0, name="S01_2.2_1 (arrays)",
    )
    assert arrays.body_weight_source == from_files.body_weight_source
    assert arrays.body_weight_n == pytest.approx(from_files.body_weight_n, rel=1e-9)
    assert arrays.l_init_m == pytest.approx(from_files.l_init_m, rel=1e-9)
    np.testing.assert_allclose(arrays.com_m, from_files.com_m, rtol=0, atol=1e-9)
    a, f = legspring.analyse(arrays), legspring.analyse(from_files)
    assert [s.rejected for s in a] == [s.rejected for s in f] and sum(s.rejected is None for s in a) >= 10
    for x, y in zip(a, f):
        assert x.touchdown_s == pytest.approx(y.touchdown_s, abs=1e-9)
        for k in ("stiffness_dimless", "stiffness_n_per_m", "rest_length_linit"):
            if x.rejected is None:
                np.testing.assert_allclose(x.profile[k], y.profile[k], rtol=1e-7, equal_nan=True)
    # K in N/m is K·BW/l_init of the dimensionless one.
    s = next(x for x in a if x.rejected is None)
    np.testing.assert_allclose(s.profile["stiffness_n_per_m"], s.profile["stiffness_dimless"] * arrays.body_weight_n / arrays.l_init_m, rtol=1e-12)
    # Force only, and arrays checked as a file's rows are.
    force_com = legspring.Trial.from_arrays(
        force_n=mot[:, 1:4], cop_m=mot[:, 4:7], rate_hz=rate, markers=positions, marker_rate_hz=1000.0, ingest__com="force"
    )
    assert force_com.com_source == "force"
    np.testing.assert_allclose(force_com.com_m, legspring.load_trial(trc, ingest__com="force").com_m, rtol=0, atol=1e-9)
    # Force alone: a CoM needs the standing height (as for a force-only file).
    assert legspring.Trial.from_arrays(force_n=mot[:, 1:4], rate_hz=rate).com_m is None
    force_only = legspring.Trial.from_arrays(force_n=mot[:, 1:4], cop_m=mot[:, 4:7], rate_hz=rate, ingest__l_init_m=1.0)
    assert force_only.com_source == "force" and force_only.l_init_m == pytest.approx(1.0, abs=1e-3)
    bad = mot[:, 1:4].copy()
    bad[1234, 1] = np.nan
    with pytest.raises(legspring.InputError, match=r"sample 1234.*finite force \(plate 1, y\)"):
        legspring.Trial.from_arrays(force_n=bad, rate_hz=rate, name="mine")
    with pytest.raises(legspring.InputError, match="marker 'HEAD'"):
        legspring.Trial.from_arrays(force_n=mot[:, 1:4], rate_hz=rate, markers={"HEAD": np.zeros((5, 2))}, marker_rate_hz=100.0)
    with pytest.raises(legspring.InputError, match="rate"):
        legspring.Trial.from_arrays(force_n=mot[:, 1:4], rate_hz=0.0)


def test_a_trial_carries_its_markers_plates_events_and_converts(tmp_path):
    trc, mot, rate, positions = _trc_mot(tmp_path / "sim")
    tr = legspring.load_trial(trc)
    assert set(tr.markers) == set(positions)
    # Read Y-up, held Z-up: the file's Y is legspring's Z.
    np.testing.assert_allclose(tr.markers["HEAD"][:, 2], positions["HEAD"][:, 1], atol=1e-9)
    assert len(tr.plates) == 1 and tr.plates[0].force_n.shape == (len(mot), 3)
    assert tr.events.empty and list(tr.events.columns) == ["label", "context", "time_s"]
    df = tr.to_pandas()
    assert df.index.name == "time_s" and len(df) == len(tr.time_s)
    assert {"grf_z_n", "cop_x_m", "com_z_m", "leg_length_m"} <= set(df.columns)
    np.testing.assert_array_equal(df["grf_z_n"].to_numpy(), tr.force_n[:, 2])
    xr = pytest.importorskip("xarray")
    ds = tr.to_xarray()
    assert isinstance(ds, xr.Dataset) and ds["force_n"].attrs["units"] == "N"
    assert ds["com_m"].sel(axis="z").values.shape == tr.time_s.shape
    assert ds.attrs["body_weight_n"] == tr.body_weight_n


LIVE_TRIAL = SAMPLE / "S02" / "S02_3.6_1.tsv.gz"


def test_live_replay_gives_the_clis_rows_and_calls_on_hop(tmp_path):
    seen = []
    hops, summary = legspring.live(replay=LIVE_TRIAL, fast=True, out=tmp_path / "py", on_hop=seen.append)
    csv = tmp_path / "cli.csv"
    subprocess.run(
        [cli(), "live", "--replay", str(LIVE_TRIAL), "--fast", "--csv", str(csv), "--out", str(tmp_path / "cli")],
        check=True,
        capture_output=True,
    )
    rows = pd.read_csv(csv)
    assert len(hops) == len(rows) == len(seen) == summary["hops"] > 40
    assert list(hops.columns[:2]) == ["touchdown_s", "takeoff_s"]
    for c in ["touchdown_s", "takeoff_s", "contact_time_s", "peak_force_bw", "k_mean_n_per_m", "l0_mean_m"]:
        np.testing.assert_allclose(hops[c].to_numpy(float), rows[c].to_numpy(float), rtol=1e-12, err_msg=c)
    assert seen[3]["hop"] == 4 and summary["counts"]["lost"] == 0
    assert Path(summary["recorded"]).exists()


def test_ctrl_c_stops_a_live_stream_and_writes_what_was_seen(tmp_path, python_handles_ctrl_c):
    import _thread
    import threading

    timer = threading.Timer(6.0, _thread.interrupt_main)
    timer.start()
    seen = []
    with pytest.raises(KeyboardInterrupt):
        legspring.live(replay=LIVE_TRIAL, out=tmp_path, on_hop=seen.append)
    timer.cancel()
    assert 0 < len(seen) < 45, len(seen)
    written = [p for p in tmp_path.iterdir() if p.suffix == ".tsv" and "_f_" not in p.name]
    assert len(written) == 1
    frames = int(written[0].read_text().split("\n")[0].split("\t")[1])
    assert 200 * 5 < frames < 200 * 8, frames


def test_the_replay_server_speaks_qtms_protocol_to_the_official_sdk(tmp_path):
    """Qualisys's own Python client (qtm-rt) reads legspring's replay server: the parameters'
    labels and plate, and every frame's markers and forces as the trial's files hold them."""
    import asyncio
    import re
    import xml.etree.ElementTree as ET

    qtm_rt = pytest.importorskip("qtm_rt")
    server = subprocess.Popen(
        [cli(), "live", "--replay", str(LIVE_TRIAL), "--fast", "--serve", "127.0.0.1:0"],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        port = int(re.search(r"on 127\.0\.0\.1:(\d+)", server.stderr.readline()).group(1))
        frames = []

        async def read():
            conn = await qtm_rt.connect("127.0.0.1", port=port, version="1.25")
            assert conn is not None
            xml = ET.fromstring(await conn.get_parameters(parameters=["general", "3d", "force"]))
            done = asyncio.get_running_loop().create_future()

            def on_packet(p):
                _, markers = p.get_3d_markers()
                _, plates = p.get_force()
                frames.append((p.framenumber, [(m.x, m.y, m.z) for m in markers], plates[0][1]))
                if len(frames) == 4000 and not done.done():
                    done.set_result(None)

            await conn.stream_frames(components=["3d", "force"], on_packet=on_packet)
            await asyncio.wait_for(done, 30)
            conn.disconnect()
            return xml

        xml = asyncio.run(read())
    finally:
        server.wait(timeout=30)
    trial = legspring.load_trial(LIVE_TRIAL)
    assert [l.find("Name").text for l in xml.iter("Label")] == list(trial.markers)
    assert float(xml.find("General/Frequency").text) == 200.0
    assert [f[0] for f in frames] == list(range(1, 4001))
    names = list(trial.markers)
    for i in [0, 1234, 3999]:
        for k, name in enumerate(names[:3]):
            want = trial.markers[name][i] * 1000.0
            np.testing.assert_allclose(frames[i][1][k], want, rtol=1e-6, atol=1e-3)
    plate = trial.plates[0]
    forces = np.array([[s.x, s.y, s.z] for f in frames for s in f[2]])
    np.testing.assert_allclose(forces, plate.force_n[: len(forces)], rtol=1e-6, atol=1e-3)
