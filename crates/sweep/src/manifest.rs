//! `DIR/manifest.json`: what the folder holds and how it is cut into chunks.

use crate::error::SweepError;
use crate::plan::ChunkPlan;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Version of the manifest format.
pub const MANIFEST_FORMAT: u32 = 1;

/// One axis of the grid, as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisInfo {
    /// Dotted job key.
    pub key: String,
    /// Number of values.
    pub len: u64,
    /// The values, each as its TOML text (`42.5`, `"qzs"`): a forced job change must keep
    /// them, since committed chunks hold the old values. Empty in folders made before 0.6.
    #[serde(default)]
    pub values: Vec<String>,
}

/// An explicit override of a refusal, recorded for the record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OverrideRecord {
    /// When, seconds since the Unix epoch.
    pub at_unix_s: f64,
    /// The flag given (e.g. `--force-job-change`).
    pub flag: String,
    /// What differed.
    pub differences: Vec<String>,
    /// The job hash before.
    pub old_job_hash: String,
    /// The job hash after.
    pub new_job_hash: String,
}

/// The manifest of a sweep folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Manifest format version ([`MANIFEST_FORMAT`]).
    pub format_version: u32,
    /// SHA-256 of the canonical job text.
    pub job_hash: String,
    /// The canonical job text (also in `DIR/job.toml`).
    pub job_text: String,
    /// Engine version that created the folder.
    pub engine_version: String,
    /// Git commit of the engine that created the folder.
    pub git_commit: String,
    /// Schema version of the chunk tables.
    pub schema_version: u32,
    /// Grid axes in declared order (f_p included if declared).
    pub axes: Vec<AxisInfo>,
    /// Number of designs.
    pub design_count: u64,
    /// Number of runs.
    pub run_count: u64,
    /// Runs per design (f_p values).
    pub fp_count: u64,
    /// Target runs per chunk the plan was made from.
    pub chunk_target_runs: u64,
    /// Designs per chunk.
    pub designs_per_chunk: u64,
    /// Number of chunks.
    pub chunk_count: u64,
    /// When the folder was created, seconds since the Unix epoch.
    pub created_unix_s: f64,
    /// Explicit overrides of refusals.
    #[serde(default)]
    pub overrides: Vec<OverrideRecord>,
}

impl Manifest {
    /// The chunk plan recorded in the manifest.
    pub fn plan(&self) -> ChunkPlan {
        ChunkPlan {
            design_count: self.design_count,
            fp_count: self.fp_count,
            designs_per_chunk: self.designs_per_chunk,
            chunk_count: self.chunk_count,
        }
    }

    /// Reads `DIR/manifest.json`; `Ok(None)` if there is none.
    pub fn load(dir: &Path) -> Result<Option<Manifest>, SweepError> {
        let p = dir.join("manifest.json");
        let text = match std::fs::read_to_string(&p) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(SweepError::io(&p, e)),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| SweepError::Malformed {
                path: p,
                message: e.to_string(),
            })
    }

    /// Reads `DIR/manifest.json`, which must exist (bad input otherwise: not a sweep folder).
    pub fn require(dir: &Path) -> Result<Manifest, SweepError> {
        Manifest::load(dir)?.ok_or_else(|| {
            SweepError::bad_input(format!(
                "{}: no manifest.json; not a sweep folder",
                dir.display()
            ))
        })
    }

    /// Writes `DIR/manifest.json` and `DIR/job.toml` atomically.
    pub fn store(&self, dir: &Path) -> Result<(), SweepError> {
        let text = serde_json::to_string_pretty(self).expect("manifest serializes");
        for (name, bytes) in [
            ("job.toml", self.job_text.as_bytes()),
            ("manifest.json", text.as_bytes()),
        ] {
            let path = dir.join(name);
            qzs_table::atomic::write_atomic(&path, bytes).map_err(|e| SweepError::io(&path, e))?;
        }
        Ok(())
    }
}

/// Whether an engine of version `ours` may continue a folder made by `theirs`:
/// same major version, and for 0.x the same minor version.
pub fn engine_compatible(ours: &str, theirs: &str) -> bool {
    let parse = |v: &str| -> Option<(u64, u64)> {
        let mut it = v.split('.');
        Some((it.next()?.parse().ok()?, it.next()?.parse().ok()?))
    };
    match (parse(ours), parse(theirs)) {
        (Some((a, b)), Some((c, d))) => a == c && (a != 0 || b == d),
        _ => ours == theirs,
    }
}

fn flatten(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// The keys that differ between two job texts, e.g. `solver.modes: 4 → 5`
/// (`(absent)` for a key only one of them has).
pub fn job_differences(old_text: &str, new_text: &str) -> Vec<String> {
    let parse = |t: &str| -> Option<BTreeMap<String, String>> {
        let v: toml::Value = toml::from_str::<toml::Table>(t)
            .ok()
            .map(toml::Value::Table)?;
        let mut m = BTreeMap::new();
        flatten("", &v, &mut m);
        Some(m)
    };
    match (parse(old_text), parse(new_text)) {
        (Some(a), Some(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter()
                .filter(|k| a.get(*k) != b.get(*k))
                .map(|k| {
                    let show = |m: &BTreeMap<String, String>| {
                        m.get(k).cloned().unwrap_or_else(|| "(absent)".into())
                    };
                    format!("{k}: {} → {}", show(&a), show(&b))
                })
                .collect()
        }
        _ if old_text != new_text => {
            vec!["the job text differs (not comparable key by key)".into()]
        }
        _ => vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_name_keys() {
        let a = "[solver]\nmodes = 4\n[bridge]\nlength_m = 50.0\n";
        let b =
            "[solver]\nmodes = 5\n[bridge]\nlength_m = 50.0\n[grid]\n\"support.beta_s\" = [0.8]\n";
        let d = job_differences(a, b);
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(d.contains(&"solver.modes: 4 → 5".to_string()), "{d:?}");
        assert!(
            d[0].starts_with("grid.support.beta_s: (absent) → "),
            "{d:?}"
        );
        assert!(job_differences(a, a).is_empty());
    }

    #[test]
    fn engine_versions() {
        assert!(engine_compatible("0.1.0", "0.1.7"));
        assert!(!engine_compatible("0.2.0", "0.1.0"));
        assert!(engine_compatible("1.2.0", "1.0.0"));
        assert!(!engine_compatible("2.0.0", "1.0.0"));
    }

    #[test]
    fn round_trip() {
        let d = tempfile::tempdir().unwrap();
        assert!(Manifest::load(d.path()).unwrap().is_none());
        let m = Manifest {
            format_version: MANIFEST_FORMAT,
            job_hash: "h".into(),
            job_text: "[solver]\nmodes = 2\n".into(),
            engine_version: "0.1.0".into(),
            git_commit: "unknown".into(),
            schema_version: 1,
            axes: vec![AxisInfo {
                key: "support.beta_s".into(),
                len: 2,
                values: vec!["0.8".into(), "0.9".into()],
            }],
            design_count: 2,
            run_count: 8,
            fp_count: 4,
            chunk_target_runs: 4,
            designs_per_chunk: 1,
            chunk_count: 2,
            created_unix_s: 1.0,
            overrides: vec![],
        };
        m.store(d.path()).unwrap();
        assert_eq!(Manifest::load(d.path()).unwrap().unwrap(), m);
        assert_eq!(
            std::fs::read_to_string(d.path().join("job.toml")).unwrap(),
            m.job_text
        );
    }
}
