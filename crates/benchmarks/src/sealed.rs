//! The log of the sealed test split (`data/evaluation/SEALED.md`): every evaluation on the sealed
//! split ([`datasets::fisheye_set::Split::Sealed`]) appends one entry — the date, each method with
//! the SHA-256 of its weights file, the exact command line, the output folder and the data's
//! manifest SHA-256 — and weights whose SHA-256 the log already holds are refused (a shipped model
//! is evaluated on the sealed split once) unless the caller says the re-use is deliberate, which
//! the entry then records.
//!
//! The log is Markdown for people; the one line this module reads back is each method's
//! `- method `NAME`: weights `PATH`, SHA-256 `HEX`` line.

use crate::method::{Method, Methods};
use crate::robotcar::RobotcarData;
use anyhow::{bail, Context, Result};
use datasets::fisheye_set::DataSummary;
use std::path::{Path, PathBuf};

/// Where `eval-robotcar` finds the log unless told otherwise: relative to the working directory,
/// which for `cargo xtask` is the repository root.
pub const DEFAULT_LOG: &str = "data/evaluation/SEALED.md";

/// The first line of every sealed log (checked, so that another file is never appended to).
pub const TITLE: &str = "# Sealed test split: every use";

/// What one method of an evaluation was, as logged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MethodUse {
    /// A classical method: nothing trained, nothing to seal.
    Classical { name: String },
    /// A network: its weights file as shown and the file's SHA-256 (hex).
    Weights { name: String, path: String, sha256: String },
    /// Imported features computed elsewhere (no weights file here).
    Features { name: String, dir: String },
}

impl MethodUse {
    fn line(&self) -> String {
        match self {
            MethodUse::Classical { name } => format!("- method `{name}`: classical (no weights)"),
            MethodUse::Weights { name, path, sha256 } => {
                format!("- method `{name}`: weights `{path}`, SHA-256 `{sha256}`")
            }
            MethodUse::Features { name, dir } => {
                format!("- method `{name}`: imported features `{dir}` (no weights file)")
            }
        }
    }
}

/// One evaluation of the sealed split, as its log entry records it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SealedUse {
    /// UTC, `YYYY-MM-DD HH:MM UTC`.
    pub date: String,
    pub methods: Vec<MethodUse>,
    /// The command line as typed (program name first).
    pub command: String,
    /// The report folder, as shown ([`shown`]).
    pub out: String,
    /// The data: name, picture count and manifest SHA-256.
    pub data: DataSummary,
    /// Where the pairs were exported to (`--export-pairs`), as shown.
    pub exported: Option<String>,
    /// A deliberate re-use of weights the log already holds.
    pub reuse: bool,
}

impl SealedUse {
    /// The use of `data` (a sealed split) by `methods`, hashing every weights file, now.
    pub fn new(
        methods: &Methods,
        data: &RobotcarData,
        command: &str,
        out: &Path,
        reuse: bool,
    ) -> Result<Self> {
        let methods = methods
            .iter()
            .map(|m| {
                Ok(match m {
                    Method::Detector { name, network: Some(n), .. } => MethodUse::Weights {
                        name: name.clone(),
                        path: shown(&n.weights),
                        sha256: datasets::fisheye_set::photos::file_sha256(&n.weights)
                            .with_context(|| format!("hashing the weights of method {name}"))?,
                    },
                    Method::Detector { name, network: None, .. } => {
                        MethodUse::Classical { name: name.clone() }
                    }
                    Method::Features { name, dir, .. } => {
                        MethodUse::Features { name: name.clone(), dir: shown(dir) }
                    }
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(SealedUse {
            date: utc_minutes(std::time::SystemTime::now()),
            methods,
            command: command.to_string(),
            out: shown(out),
            data: DataSummary::of_folder(&data.images)?,
            exported: data.inputs.export_pairs.as_deref().map(shown),
            reuse,
        })
    }

    /// The SHA-256 of every weights file evaluated.
    pub fn weights_sha256(&self) -> impl Iterator<Item = (&str, &str)> {
        self.methods.iter().filter_map(|m| match m {
            MethodUse::Weights { name, sha256, .. } => Some((name.as_str(), sha256.as_str())),
            _ => None,
        })
    }

    /// The entry in Markdown: a `## date` heading and one line per item.
    pub fn markdown(&self) -> String {
        let mut lines = vec![
            format!("## {}{}", self.date, if self.reuse { " — deliberate re-use" } else { "" }),
            String::new(),
            format!("- command: `{}`", self.command),
            format!("- output: `{}`", self.out),
            format!(
                "- data: `{}`, {} pictures, manifest SHA-256 `{}`",
                self.data.name,
                self.data.count,
                self.data.manifest_sha256.as_deref().unwrap_or("none")
            ),
        ];
        lines.extend(self.methods.iter().map(MethodUse::line));
        if let Some(dir) = &self.exported {
            lines.push(format!("- pairs exported to `{dir}`"));
        }
        lines.push(if self.reuse {
            "- use: a deliberate re-use (`--sealed-reuse`): weights evaluated here before".into()
        } else {
            "- use: the first evaluation of these weights on the sealed split".into()
        });
        lines.join("\n") + "\n"
    }
}

/// The sealed log, read.
#[derive(Clone, Debug)]
pub struct SealedLog {
    path: PathBuf,
    text: String,
}

impl SealedLog {
    /// Read the log at `path`. Its folder must exist (relative paths are from the working
    /// directory: run from the repository root or give the path), and so must the file, beginning
    /// with [`TITLE`]: an evaluation of the sealed split is never run without its log.
    pub fn open(path: &Path) -> Result<SealedLog> {
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            bail!(
                "the sealed log's folder {} does not exist (the log is {DEFAULT_LOG} of the repository: run \
                 from the repository root, or give --sealed-log FILE)",
                folder.display()
            );
        }
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
                "no sealed log at {}: every evaluation of the sealed test split is logged, so the log must \
                 exist first (the repository's is {DEFAULT_LOG}; a new log starts with the line {TITLE:?})",
                path.display()
            ),
            Err(e) => return Err(e).with_context(|| format!("reading the sealed log {}", path.display())),
        };
        if !text.starts_with(TITLE) {
            bail!("{} is not a sealed log: its first line is not {TITLE:?}", path.display());
        }
        Ok(SealedLog { path: path.to_path_buf(), text })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The entries (by their headings) that list weights with this SHA-256.
    pub fn entries_with(&self, sha256: &str) -> Vec<String> {
        let mut heading = None;
        let mut found = Vec::new();
        for line in self.text.lines() {
            if let Some(h) = line.strip_prefix("## ") {
                heading = Some(h.trim().to_string());
            } else if logged_sha256(line) == Some(sha256) {
                let h = heading.clone().unwrap_or_else(|| "an entry".into());
                if !found.contains(&h) {
                    found.push(h);
                }
            }
        }
        found
    }

    /// Refuse `u` when the log already holds one of its weights and `u` is not a deliberate
    /// re-use; say which weights and which entries.
    pub fn check(&self, u: &SealedUse) -> Result<()> {
        if u.reuse {
            return Ok(());
        }
        let seen: Vec<String> = u
            .weights_sha256()
            .filter_map(|(name, sha)| {
                let entries = self.entries_with(sha);
                (!entries.is_empty())
                    .then(|| format!("{name} (SHA-256 {sha}; logged {})", entries.join(", ")))
            })
            .collect();
        if !seen.is_empty() {
            bail!(
                "refusing to evaluate on the sealed test split weights it has seen before: {}. A shipped model is \
                 evaluated on the sealed split once (log {}); evaluate it on the development split, or pass \
                 --sealed-reuse to re-use the sealed split deliberately (the entry says so)",
                seen.join("; "),
                self.path.display()
            );
        }
        Ok(())
    }

    /// Append the entry of `u` and write the log atomically.
    pub fn append(&mut self, u: &SealedUse) -> Result<()> {
        let mut text = self.text.trim_end().to_string();
        text.push_str("\n\n");
        text.push_str(&u.markdown());
        atomic_file::write_bytes(&self.path, text.as_bytes())
            .with_context(|| format!("writing the sealed log {}", self.path.display()))?;
        self.text = text;
        Ok(())
    }
}

/// An admitted evaluation of the sealed split: its log, checked, and the entry to append once the
/// evaluation is done ([`SealedGate::record`]).
#[derive(Debug)]
pub struct SealedGate {
    pub log: SealedLog,
    pub entry: SealedUse,
}

impl SealedGate {
    /// For an evaluation of `data` by `methods` (run as `command`, reported into `out`): `None`
    /// when `data` is not a sealed split; else the log at `log_path`, read and checked against
    /// the methods' weights ([`SealedLog::check`]), with the entry to record. `reuse` outside the
    /// sealed split is an error (it would say nothing).
    pub fn admit(
        log_path: &Path,
        methods: &Methods,
        data: &RobotcarData,
        command: &str,
        out: &Path,
        reuse: bool,
    ) -> Result<Option<SealedGate>> {
        if data.split != Some(datasets::fisheye_set::Split::Sealed) {
            if reuse {
                bail!(
                    "--sealed-reuse applies to the sealed test split only, and {} is not one",
                    data.images.display()
                );
            }
            return Ok(None);
        }
        let log = SealedLog::open(log_path)?;
        let entry = SealedUse::new(methods, data, command, out, reuse)?;
        log.check(&entry)?;
        Ok(Some(SealedGate { log, entry }))
    }

    /// Append the entry to the log (atomically).
    pub fn record(mut self) -> Result<()> {
        self.log.append(&self.entry)
    }
}

/// The SHA-256 of a method line of the log (`- method `…`: weights `…`, SHA-256 `HEX``).
fn logged_sha256(line: &str) -> Option<&str> {
    let rest = line.trim_start().strip_prefix("- method ")?;
    let (_, tail) = rest.split_once("SHA-256 `")?;
    let hex = tail.split('`').next()?;
    (hex.len() == 64 && hex.bytes().all(|b| b.is_ascii_hexdigit())).then_some(hex)
}

/// A path as the log shows it: relative to the working directory when inside it (the repository's
/// own files), else as reports show paths.
pub fn shown(path: &Path) -> String {
    let full = crate::report::canonical_path(path);
    let cwd = std::env::current_dir().ok().map(|d| crate::report::canonical_path(&d));
    match cwd.as_deref().and_then(|d| full.strip_prefix(d).ok()) {
        Some(rel) if !rel.as_os_str().is_empty() => rel.display().to_string(),
        _ => full.display().to_string(),
    }
}

/// A command line as one string: the program's file name, then every argument, single-quoted
/// where the shell would otherwise split or expand it.
pub fn command_line(args: impl IntoIterator<Item = String>) -> String {
    let mut args = args.into_iter();
    let program = args
        .next()
        .map(|p| Path::new(&p).file_name().map_or(p.clone(), |n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "fsp".into());
    let quote = |a: String| {
        let plain =
            !a.is_empty() && a.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_=.,/:@%+".contains(&b));
        if plain {
            a
        } else {
            format!("'{}'", a.replace('\'', r"'\''"))
        }
    };
    std::iter::once(program).chain(args.map(quote)).collect::<Vec<_>>().join(" ")
}

/// `t` in UTC to the minute: `YYYY-MM-DD HH:MM UTC`.
pub fn utc_minutes(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let [y, m, d] = civil_from_days(days as i64);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

/// The proleptic Gregorian date of `z` days after 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> [i64; 3] {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    [yoe + era * 400 + i64::from(m <= 2), m, d]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, UNIX_EPOCH};

    fn a_use(reuse: bool, sha: &str) -> SealedUse {
        SealedUse {
            date: "2025-01-02 03:04 UTC".into(),
            methods: vec![
                MethodUse::Classical { name: "fast".into() },
                MethodUse::Weights {
                    name: "net".into(),
                    path: "data/net.safetensors".into(),
                    sha256: sha.into(),
                },
                MethodUse::Features { name: "aliked".into(), dir: "feats/aliked".into() },
            ],
            command: "fsp eval-robotcar --split sealed --out 'my out'".into(),
            out: "my out".into(),
            data: DataSummary {
                name: "fisheye-set/sealed".into(),
                path: "/x".into(),
                count: 300,
                manifest_sha256: Some("ab".repeat(32)),
            },
            exported: None,
            reuse,
        }
    }

    fn new_log(dir: &Path) -> PathBuf {
        let path = dir.join("SEALED.md");
        std::fs::write(&path, format!("{TITLE}\n\nThe rule.\n")).unwrap();
        path
    }

    #[test]
    fn dates_match_reference_values() {
        // Reference values: `date -u -d @SECONDS`.
        let at = |s: u64| utc_minutes(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01 00:00 UTC");
        assert_eq!(at(951_825_600), "2000-02-29 12:00 UTC");
        assert_eq!(at(1_735_689_599), "2024-12-31 23:59 UTC");
        assert_eq!(at(4_107_542_400), "2100-03-01 00:00 UTC");
    }

    #[test]
    fn command_lines_are_quoted_where_a_shell_would_split_them() {
        let args = ["/opt/bin/fsp", "eval-robotcar", "--out", "a b", "--methods", "x=w.safetensors", "it's"];
        assert_eq!(
            command_line(args.map(String::from)),
            r"fsp eval-robotcar --out 'a b' --methods x=w.safetensors 'it'\''s'"
        );
    }

    #[test]
    fn an_entry_lists_every_method_and_reads_back_its_weights() {
        let sha = "0123456789abcdef".repeat(4);
        let md = a_use(false, &sha).markdown();
        assert!(md.starts_with("## 2025-01-02 03:04 UTC\n\n- command: `fsp eval-robotcar"), "{md}");
        assert!(md.contains("- method `fast`: classical (no weights)"), "{md}");
        assert!(
            md.contains(&format!("- method `net`: weights `data/net.safetensors`, SHA-256 `{sha}`")),
            "{md}"
        );
        assert!(md.contains("- method `aliked`: imported features `feats/aliked`"), "{md}");
        assert!(md.contains(&format!("manifest SHA-256 `{}`", "ab".repeat(32))), "{md}");
        let lines: Vec<&str> = md.lines().filter_map(logged_sha256).collect();
        assert_eq!(lines, [sha.as_str()], "only the weights line is read back, not the manifest's");
    }

    #[test]
    fn weights_are_refused_the_second_time_unless_the_re_use_is_deliberate() {
        let d = tempfile::tempdir().unwrap();
        let path = new_log(d.path());
        let sha = "f".repeat(64);
        let mut log = SealedLog::open(&path).unwrap();
        log.check(&a_use(false, &sha)).unwrap();
        log.append(&a_use(false, &sha)).unwrap();
        // Read again from disk: the entry is there and the same weights are refused by name.
        let mut log = SealedLog::open(&path).unwrap();
        assert_eq!(log.entries_with(&sha), ["2025-01-02 03:04 UTC"]);
        let e = log.check(&a_use(false, &sha)).unwrap_err().to_string();
        assert!(e.contains("net (SHA-256 ffff") && e.contains("2025-01-02 03:04 UTC"), "{e}");
        assert!(e.contains("--sealed-reuse"), "{e}");
        // Other weights pass; a deliberate re-use passes and is logged as such.
        log.check(&a_use(false, &"e".repeat(64))).unwrap();
        log.check(&a_use(true, &sha)).unwrap();
        log.append(&a_use(true, &sha)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(&format!("{TITLE}\n\nThe rule.\n\n## 2025-01-02")), "{text}");
        assert!(text.contains("## 2025-01-02 03:04 UTC — deliberate re-use"), "{text}");
        assert!(text.contains("- use: a deliberate re-use (`--sealed-reuse`)"), "{text}");
        assert_eq!(SealedLog::open(&path).unwrap().entries_with(&sha).len(), 2);
        // No temporary file is left beside the log.
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_missing_folder_file_or_title_is_refused_by_name() {
        let d = tempfile::tempdir().unwrap();
        let e = SealedLog::open(&d.path().join("nowhere/SEALED.md")).unwrap_err().to_string();
        assert!(e.contains("nowhere") && e.contains("does not exist") && e.contains("--sealed-log"), "{e}");
        let e = SealedLog::open(&d.path().join("SEALED.md")).unwrap_err().to_string();
        assert!(e.contains("no sealed log at") && e.contains(TITLE), "{e}");
        let other = d.path().join("README.md");
        std::fs::write(&other, "# Something else\n").unwrap();
        let e = SealedLog::open(&other).unwrap_err().to_string();
        assert!(e.contains("README.md is not a sealed log"), "{e}");
    }
}
