//! A cohort with bad trials: each is named with its reason, the others are unaffected, and the
//! exit code is non-zero.

use crate::common::*;

#[test]
fn corrupted_trial_is_reported_and_the_rest_equals_a_clean_run() {
    let d = tmp("corrupt");
    let c = d.join("cohort");
    cohort(&c, "2.2,3.6", "8");
    let clean = d.join("clean");
    assert!(
        legspring(&["run", c.to_str().unwrap(), "--out", clean.to_str().unwrap()])
            .status
            .success()
    );
    // Truncate one force export in the middle of a line, and put text into another's data.
    let victim = c.join("S02/S02_3.6_1_f_1.tsv");
    let text = std::fs::read_to_string(&victim).unwrap();
    std::fs::write(&victim, &text[..text.len() / 2]).unwrap();
    let victim2 = c.join("S03/S03_2.2_1.tsv");
    let t2 =
        std::fs::read_to_string(&victim2)
            .unwrap()
            .replacen("\n100\t0.099\t", "\n100\t0.099\tx", 1);
    std::fs::write(&victim2, t2).unwrap();
    let o = d.join("out");
    let out = legspring(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("S02_3.6_1_f_1.tsv") && err.contains("S03_2.2_1.tsv"),
        "{err}"
    );
    assert!(
        err.contains("line 112"),
        "the bad field's line is named: {err}"
    );
    let (h, fails) = read_csv(&o.join("failures.csv"));
    assert_eq!(fails.len(), 2);
    let e = col(&h, "error");
    assert!(
        fails
            .iter()
            .any(|r| r[e].contains("truncated") || r[e].contains("fields")),
        "{fails:?}"
    );
    // Every other trial's rows are identical to the clean run's, except the outlier distance,
    // which by definition is relative to the other stances of the condition.
    for t in ["stances.csv", "profiles.csv"] {
        let (hc, rc) = read_csv(&clean.join(t));
        let (_, ro) = read_csv(&o.join(t));
        let (s, cnd) = (col(&hc, "subject"), col(&hc, "condition"));
        let relative: Vec<usize> = ["outlier_distance", "outlier"]
            .iter()
            .filter_map(|n| hc.iter().position(|h| h == n))
            .collect();
        let own = |r: &Vec<String>| -> Vec<String> {
            r.iter()
                .enumerate()
                .filter(|(i, _)| !relative.contains(i))
                .map(|(_, v)| v.clone())
                .collect()
        };
        let keep = |r: &&Vec<String>| {
            !((r[s] == "S02" && r[cnd] == "3.6") || (r[s] == "S03" && r[cnd] == "2.2"))
        };
        let expected: Vec<Vec<String>> = rc.iter().filter(keep).map(own).collect();
        let got: Vec<Vec<String>> = ro.iter().map(own).collect();
        assert_eq!(expected, got, "{t}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_flags_and_paths_give_clear_errors() {
    let out = legspring(&["run", "/nonexistent/folder", "--out", "/tmp/legspring-x"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such file or folder"));
    let out = legspring(&["run", "/tmp", "--out", "/tmp/legspring-x", "--shard", "3/2"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shard"));
    let out = legspring(&["settings", "--set", "estimate.no_such_setting=1"]);
    assert!(!out.status.success());
    let out = legspring(&["settings", "--set", "estimate.cutoff_hz=20"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("cutoff_hz = 20"));
}
