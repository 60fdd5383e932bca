//! An all-or-nothing report. Each report is written whole into a folder of its own,
//! `OUT/.reports/<token>/`, beside the live one; when every file of it is on disk, one
//! `rename` of the symbolic link `OUT/.report` switches readers from the old report to the new
//! one. The names a user opens (`OUT/index.html`, `OUT/profiles.csv`, `OUT/figures/`, …) are
//! links through `.report`, made once. A run that fails or is killed while it writes leaves the
//! previous report whole; its folder and temporary files are removed by the next run, and
//! pages and figures of trials no longer in the cohort go with the report they belonged to.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The link to the live report, relative to the output folder.
const LIVE: &str = ".report";
/// The folder that holds the reports (the live one and, while one is written, the next).
const REPORTS: &str = ".reports";
/// Temporary files of atomic writes from another host are removed after this long.
const FOREIGN_TEMPORARY_AGE: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

/// The folder of the live report (`OUT/.report`, a link), if there is one.
pub fn live(out: &Path) -> Option<PathBuf> {
    let link = out.join(LIVE);
    link.is_dir().then_some(link)
}

/// A report being written: its folder, not yet visible. Dropped without [`Staging::commit`]
/// (an error on the way), its folder is removed and the live report stays as it was.
pub struct Staging {
    out: PathBuf,
    name: String,
    /// The folder to write the report into.
    pub dir: PathBuf,
    committed: bool,
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

impl Staging {
    /// A new, empty report folder under `out`.
    pub fn begin(out: &Path) -> Result<Staging> {
        let name = format!(
            "{}-{}-{:x}",
            base::fsio::host_name(),
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos())
        );
        let dir = out.join(REPORTS).join(&name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(Staging {
            out: out.to_path_buf(),
            name,
            dir,
            committed: false,
        })
    }

    /// Switches the report in: syncs it, links every top-level name of it from `out`, points
    /// `out/.report` at it with one rename, then removes the report it replaced and links to
    /// names it no longer has.
    pub fn commit(mut self) -> Result<()> {
        let out = &self.out;
        base::fsio::sync_filesystem(&self.dir)
            .with_context(|| format!("syncing {}", self.dir.display()))?;
        let previous = std::fs::read_link(out.join(LIVE)).ok();
        let mut names = Vec::new();
        for e in std::fs::read_dir(&self.dir)
            .with_context(|| format!("listing {}", self.dir.display()))?
        {
            let name = e
                .with_context(|| format!("listing {}", self.dir.display()))?
                .file_name();
            if !name.to_string_lossy().starts_with('.') {
                names.push(name);
            }
        }
        names.sort();
        for name in &names {
            link_through_live(out, name)?;
        }
        let target = Path::new(REPORTS).join(&self.name);
        replace_with_link(&out.join(LIVE), &target)?;
        self.committed = true;
        sync_folder(out)?;
        if let Some(old) = previous.filter(|p| *p != target) {
            let _ = std::fs::remove_dir_all(out.join(old));
        }
        remove_dangling_links(out)?;
        Ok(())
    }
}

/// Makes `out/name` a link to `.report/name`; an entry of an older layout (a plain file or
/// folder of that name) is replaced.
fn link_through_live(out: &Path, name: &std::ffi::OsStr) -> Result<()> {
    let path = out.join(name);
    let target = Path::new(LIVE).join(name);
    if std::fs::read_link(&path).is_ok_and(|t| t == target) {
        return Ok(());
    }
    if std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir()) {
        std::fs::remove_dir_all(&path)
            .with_context(|| format!("replacing the old folder {}", path.display()))?;
    }
    replace_with_link(&path, &target)
}

/// Atomically makes `path` a symbolic link to `target`: a link made under a temporary name,
/// renamed over `path`.
fn replace_with_link(path: &Path, target: &Path) -> Result<()> {
    let tmp = base::fsio::temp_path(path);
    std::os::unix::fs::symlink(target, &tmp)
        .with_context(|| format!("linking {}", path.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::Error::new(e).context(format!("switching {}", path.display()))
    })
}

/// Syncs a folder's entries (its renames) to disk.
fn sync_folder(dir: &Path) -> Result<()> {
    std::fs::File::open(dir)
        .and_then(|f| f.sync_all())
        .with_context(|| format!("syncing {}", dir.display()))
}

/// Removes links of `out` through `.report` whose name the live report no longer has.
fn remove_dangling_links(out: &Path) -> Result<()> {
    for e in std::fs::read_dir(out).with_context(|| format!("listing {}", out.display()))? {
        let path = e
            .with_context(|| format!("listing {}", out.display()))?
            .path();
        let through_live = std::fs::read_link(&path).is_ok_and(|t| t.starts_with(LIVE));
        if through_live && !path.exists() {
            let _ = std::fs::remove_file(&path);
        }
    }
    Ok(())
}

/// Removes what killed or failed runs left in `out`: report folders other than the live one,
/// and temporary files of atomic writes (in `out` and `out/cache`) whose writer is gone (a
/// process of this host that no longer runs; on another host, a file older than a day).
/// Called under the output lock. Returns how many entries it removed.
pub fn remove_leftovers(out: &Path) -> usize {
    let mut removed = 0;
    let live_target = std::fs::read_link(out.join(LIVE)).ok();
    if let Ok(rd) = std::fs::read_dir(out.join(REPORTS)) {
        for e in rd.flatten() {
            let rel = Path::new(REPORTS).join(e.file_name());
            if live_target.as_deref() != Some(rel.as_path())
                && std::fs::remove_dir_all(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    for dir in [out.to_path_buf(), out.join("cache")] {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if writer_is_gone(&name, &e) && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

/// Whether `name` is a temporary file of [`base::fsio::temp_path`] whose writer is gone.
fn writer_is_gone(name: &str, entry: &std::fs::DirEntry) -> bool {
    let Some((_, rest)) = name.split_once(".tmp-") else {
        return false;
    };
    // `{host}-{pid}-{counter}{ext}`: the host may hold `-`, the pid and counter do not.
    let mut parts = rest.rsplitn(3, '-');
    let (_counter, pid, host) = (parts.next(), parts.next(), parts.next());
    let (Some(pid), Some(host)) = (pid.and_then(|p| p.parse::<u32>().ok()), host) else {
        return false;
    };
    if host == base::fsio::host_name() {
        return pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists();
    }
    entry
        .metadata()
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age > FOREIGN_TEMPORARY_AGE)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("legspring-publish-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn write_report(s: &Staging, files: &[(&str, &str)]) {
        for (rel, text) in files {
            let p = s.dir.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
    }

    #[test]
    fn a_report_is_switched_in_whole_and_the_old_one_goes_with_its_pages() {
        let out = dir("switch");
        // An older layout's plain files are replaced by links.
        std::fs::write(out.join("index.html"), "legacy").unwrap();
        std::fs::create_dir_all(out.join("trials")).unwrap();
        std::fs::write(out.join("trials/gone.html"), "legacy").unwrap();
        let a = Staging::begin(&out).unwrap();
        write_report(
            &a,
            &[
                ("index.html", "one"),
                ("trials/A.html", "a"),
                ("trials/B.html", "b"),
                ("extra.csv", "x"),
            ],
        );
        a.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("index.html")).unwrap(),
            "one"
        );
        assert!(out.join("trials/A.html").exists() && !out.join("trials/gone.html").exists());
        // A report being written is invisible; abandoned, it leaves the live one whole.
        let b = Staging::begin(&out).unwrap();
        write_report(&b, &[("index.html", "half")]);
        assert_eq!(
            std::fs::read_to_string(out.join("index.html")).unwrap(),
            "one"
        );
        drop(b);
        assert_eq!(
            std::fs::read_to_string(out.join("trials/B.html")).unwrap(),
            "b"
        );
        // The next report drops a trial and a table: their names go with it.
        let c = Staging::begin(&out).unwrap();
        write_report(&c, &[("index.html", "two"), ("trials/A.html", "a2")]);
        c.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("index.html")).unwrap(),
            "two"
        );
        assert!(!out.join("trials/B.html").exists());
        assert!(std::fs::symlink_metadata(out.join("extra.csv")).is_err());
        assert_eq!(std::fs::read_dir(out.join(REPORTS)).unwrap().count(), 1);
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn leftovers_of_dead_writers_are_removed_and_live_ones_kept() {
        let out = dir("leftovers");
        std::fs::create_dir_all(out.join("cache")).unwrap();
        let live = Staging::begin(&out).unwrap();
        write_report(&live, &[("index.html", "x")]);
        live.commit().unwrap();
        let killed = Staging::begin(&out).unwrap();
        write_report(&killed, &[("index.html", "half")]);
        let host = base::fsio::host_name();
        let dead = format!(".e.msgpack.tmp-{host}-999999999-3.msgpack");
        let mine = format!(".f.msgpack.tmp-{host}-{}-4.msgpack", std::process::id());
        let foreign = ".g.csv.tmp-otherhost-12-1.csv";
        for name in [&dead, &mine] {
            std::fs::write(out.join("cache").join(name), "t").unwrap();
        }
        std::fs::write(out.join(foreign), "t").unwrap();
        assert_eq!(remove_leftovers(&out), 2);
        assert!(!killed.dir.exists() && !out.join("cache").join(&dead).exists());
        assert!(
            out.join("cache").join(&mine).exists(),
            "a running writer's file is kept"
        );
        assert!(
            out.join(foreign).exists(),
            "a recent file of another host is kept"
        );
        assert_eq!(
            std::fs::read_to_string(out.join("index.html")).unwrap(),
            "x"
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}
