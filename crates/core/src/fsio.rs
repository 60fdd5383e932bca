//! Files in and out, in one place: bounded reads of regular files only, atomic writes with
//! temporary names unique per host, process and writer, and file-name-safe stems for names
//! that are data (subject ids, condition labels).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why a bounded read refused a file.
#[derive(Debug, thiserror::Error)]
pub enum FsError {
    /// The system refused a read.
    #[error("{}: cannot read file", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// Not a regular file.
    #[error("{}: expected a regular file, found {kind}", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is instead (`a folder`, `a device, FIFO or socket`).
        kind: &'static str,
    },
    /// Larger than the bound (or inflating beyond it).
    #[error("{}: expected at most {max} bytes, found a file that {verb} {found} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Bytes seen.
        found: u64,
        /// The bound, bytes.
        max: u64,
        /// How it got there (`is`, `grew while read to`, `decompresses to more than`).
        verb: &'static str,
    },
    /// A gzip stream that does not inflate to its end.
    #[error("{}: expected a complete gzip stream, found a damaged or truncated gzip stream after {after} bytes of output ({why})", path.display())]
    Gzip {
        /// The file.
        path: PathBuf,
        /// Bytes inflated before the damage.
        after: usize,
        /// The decoder's complaint.
        why: String,
    },
}

/// A bounded read's result.
pub type Result<T> = std::result::Result<T, FsError>;

fn io(path: &Path, source: std::io::Error) -> FsError {
    FsError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Default upper bound on one input file, and on what a compressed one inflates to: 256 MiB.
/// A 30 s, 1 kHz QTM export of 17 markers is ≈ 15 MB.
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 256 << 20;

/// Reads a whole input file, refusing anything that is not a regular file (a FIFO, a device
/// such as `/dev/zero`, a folder) and files larger than `max_bytes`, before allocating.
pub fn read_input(path: &Path, max_bytes: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| io(path, e))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder"
        } else {
            "a device, FIFO or socket"
        };
        return Err(FsError::NotAFile {
            path: path.to_path_buf(),
            kind,
        });
    }
    if meta.len() > max_bytes {
        return Err(too_large(path, meta.len(), max_bytes, "is"));
    }
    let f = std::fs::File::open(path).map_err(|e| io(path, e))?;
    let mut out = Vec::new();
    out.try_reserve_exact(meta.len() as usize)
        .map_err(|_| too_large(path, meta.len(), max_bytes, "is"))?;
    f.take(max_bytes + 1)
        .read_to_end(&mut out)
        .map_err(|e| io(path, e))?;
    if out.len() as u64 > max_bytes {
        return Err(too_large(
            path,
            out.len() as u64,
            max_bytes,
            "grew while read to",
        ));
    }
    Ok(out)
}

/// Inflates a gzip stream (all members), stopping with an error once the output would pass
/// `max_bytes`: a decompression bomb costs at most `max_bytes` of memory.
pub fn gunzip_bounded(path: &Path, raw: &[u8], max_bytes: u64) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut rd = flate2::read::MultiGzDecoder::new(raw).take(max_bytes + 1);
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = match rd.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                return Err(FsError::Gzip {
                    path: path.to_path_buf(),
                    after: out.len(),
                    why: e.to_string(),
                })
            }
        };
        if out.len() as u64 + n as u64 > max_bytes {
            return Err(too_large(
                path,
                out.len() as u64 + n as u64,
                max_bytes,
                "decompresses to more than",
            ));
        }
        out.try_reserve(n).map_err(|_| {
            too_large(
                path,
                out.len() as u64,
                max_bytes,
                "decompresses to more than",
            )
        })?;
        out.extend_from_slice(&buf[..n]);
    }
    Ok(out)
}

fn too_large(path: &Path, found: u64, max: u64, verb: &'static str) -> FsError {
    FsError::TooLarge {
        path: path.to_path_buf(),
        found,
        max,
        verb,
    }
}

/// A temporary name beside `path`, unique per host, process and call: concurrent writers (threads,
/// processes, cluster nodes sharing a network folder) never share one.
pub fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(
        ".{name}.tmp-{}-{}-{}{ext}",
        host_name(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ))
}

/// This machine's host name, reduced to file-name-safe characters (`host` if unknown).
pub fn host_name() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default();
    let h: String = raw
        .trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
        .take(32)
        .collect();
    if h.is_empty() {
        "host".into()
    } else {
        h
    }
}

/// When an atomically written file reaches the disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Synced before it is renamed into place: after a power loss it is the old file or the
    /// new one (run.json, the report's reuse record, simulated trials).
    Synced,
    /// Renamed into place unsynced; the writer syncs the file system once when it has written
    /// them all ([`sync_filesystem`]). For files a later run can rebuild: the report's (a power
    /// loss while they are written can leave one empty, which the next run's report check
    /// finds and rewrites), the trials' cache entries (an empty one reads as missing and the
    /// trial is analysed again), the cache's record of the input (`merge` refuses an empty
    /// one, naming it) and `failures.csv` (rewritten by every run). One sync instead of one
    /// per file (what it saves: BENCHMARKS.md).
    Deferred,
}

/// Writes `bytes` to `path` atomically: a unique temporary file in the same folder, synced, then
/// renamed into place. Readers see the old file or the new one, never a half-written one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, Durability::Synced, |f| f.write_all(bytes))
}

/// Writes `bytes` to `path` atomically like [`write_atomic`], but unsynced
/// ([`Durability::Deferred`]): the writer syncs the file system once it has written them all.
pub fn write_atomic_deferred(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, Durability::Deferred, |f| f.write_all(bytes))
}

/// Runs `write` on a unique temporary file beside `path`, syncs it (as `durability` says) and
/// renames it into place; the temporary file is removed if anything fails.
pub fn write_atomic_with(
    path: &Path,
    durability: Durability,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        match durability {
            Durability::Synced => f.sync_all()?,
            Durability::Deferred => start_writeback(&f),
        }
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Asks the kernel to start writing `f`'s data to disk now, without waiting for it (Linux
/// `sync_file_range(SYNC_FILE_RANGE_WRITE)`; elsewhere nothing). A hint only: a deferred file is
/// durable once [`sync_filesystem`] returns, which then has less left to wait for
/// (BENCHMARKS.md).
fn start_writeback(f: &std::fs::File) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: the descriptor is open (`f` is borrowed); the call only starts writeback, and
        // its result is ignored because the later sync reports any failure to write.
        unsafe {
            libc::sync_file_range(f.as_raw_fd(), 0, 0, libc::SYNC_FILE_RANGE_WRITE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = f;
}

/// Syncs the file system that holds `dir` (Linux `syncfs`): what [`Durability::Deferred`]
/// writes promise their writer does once. Elsewhere each file under `dir` is synced.
pub fn sync_filesystem(dir: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let d = std::fs::File::open(dir)?;
        // SAFETY: syncfs takes an open descriptor, which `d` holds until after the call.
        if unsafe { libc::syncfs(d.as_raw_fd()) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    {
        fn each(dir: &Path) -> std::io::Result<()> {
            for e in std::fs::read_dir(dir)? {
                let p = e?.path();
                if p.is_dir() {
                    each(&p)?;
                } else {
                    std::fs::File::open(&p)?.sync_all()?;
                }
            }
            Ok(())
        }
        each(dir)
    }
}

/// A file-name-safe stem for names that are data: the name itself when it is short and made of
/// ASCII letters, digits, `.`, `-` and `_` only (and does not start with `.`); otherwise its safe
/// characters (others as `_`, at most 40) plus `~` and 16 hex digits of a hash of the whole name,
/// so distinct names never share a file.
pub fn safe_stem(name: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_');
    if !name.is_empty() && name.len() <= 64 && !name.starts_with('.') && name.chars().all(plain) {
        return name.to_string();
    }
    let readable: String = name
        .chars()
        .take(40)
        .map(|c| if plain(c) { c } else { '_' })
        .collect();
    format!(
        "{}~{:016x}",
        readable.trim_start_matches('.'),
        fnv1a64(name.as_bytes())
    )
}

/// FNV-1a, 64 bit: a small, stable hash for names (not for content).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("legspring-fsio-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn safe_stems_are_injective_and_plain_names_stay() {
        assert_eq!(safe_stem("S01"), "S01");
        assert_eq!(safe_stem("1.2"), "1.2");
        let names = [
            "S 1",
            "S_1",
            "S/1",
            "İİİİ",
            "ÖÖÖÖ",
            "..",
            ".",
            "",
            &"x".repeat(250),
        ];
        let stems: std::collections::BTreeSet<String> =
            names.iter().map(|n| safe_stem(n)).collect();
        assert_eq!(stems.len(), names.len());
        for s in &stems {
            assert!(
                !s.contains('/') && !s.starts_with('.') && s.len() <= 64,
                "{s}"
            );
        }
    }

    #[test]
    fn temp_names_are_unique_per_call() {
        let p = Path::new("/x/table.csv");
        let (a, b) = (temp_path(p), temp_path(p));
        assert_ne!(a, b);
        assert!(a.to_string_lossy().ends_with(".csv"));
    }

    #[test]
    fn non_regular_and_oversized_inputs_are_refused_before_reading() {
        let e = read_input(Path::new("/dev/zero"), 1 << 20)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/dev/zero") && e.contains("regular file"), "{e}");
        let d = dir("big");
        let p = d.join("big.tsv");
        std::fs::write(&p, vec![b'1'; 2000]).unwrap();
        let e = read_input(&p, 1000).unwrap_err();
        assert!(
            matches!(
                e,
                FsError::TooLarge {
                    found: 2000,
                    max: 1000,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("big.tsv"), "{e}");
        assert_eq!(read_input(&p, 2000).unwrap().len(), 2000);
        let e = read_input(&d, 1000).unwrap_err().to_string();
        assert!(e.contains("folder"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn decompression_stops_at_the_bound() {
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        gz.write_all(&vec![b'0'; 10 << 20]).unwrap();
        let raw = gz.finish().unwrap();
        assert!(raw.len() < 100_000);
        let e = gunzip_bounded(Path::new("bomb.tsv.gz"), &raw, 1 << 20)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bomb.tsv.gz") && e.contains("decompresses to more than"),
            "{e}"
        );
        assert_eq!(
            gunzip_bounded(Path::new("b"), &raw, 10 << 20)
                .unwrap()
                .len(),
            10 << 20
        );
        let e = gunzip_bounded(Path::new("cut.gz"), &raw[..raw.len() / 2], 64 << 20)
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporaries() {
        let d = dir("atomic");
        let p = d.join("t.csv");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        for durability in [Durability::Synced, Durability::Deferred] {
            let err = write_atomic_with(&p, durability, |_| Err(std::io::Error::other("boom")));
            assert!(err.is_err());
            assert_eq!(std::fs::read(&p).unwrap(), b"two");
            assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        }
        // A deferred write is in place at once, and the one sync after it succeeds.
        write_atomic_deferred(&p, b"three").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"three");
        sync_filesystem(&d).unwrap();
        assert!(sync_filesystem(&d.join("missing")).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }
}
