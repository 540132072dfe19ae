//! Demonstration datasets: a directory with one Parquet file per episode and a
//! `manifest.json` (schema, units, sample rate, scenario, seeds, labels, software
//! version), readable by pandas/pyarrow without our code.
//!
//! Writes are atomic per episode: each file is written under a temporary name and
//! renamed into place, and the manifest is rewritten (also atomically) after every
//! episode, so an interrupted collection keeps the episodes it finished.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::Compression;
use parquet::column::reader::ColumnReader;
use parquet::data_type::DoubleType;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use serde::{Deserialize, Serialize};

/// Format tag of `manifest.json`.
pub const FORMAT: &str = "simbench-dataset";
/// Version of the dataset layout.
pub const FORMAT_VERSION: u32 = 1;

/// Why a dataset could not be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// File-system trouble (unwritable path, full disk, missing file).
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The directory already holds a dataset.
    #[error(
        "{0} already exists and is not empty: choose another --out or pass --force to overwrite it"
    )]
    Exists(PathBuf),
    /// A Parquet file is corrupt or has the wrong layout.
    #[error("{path}: {message}")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The manifest is missing, corrupt or of another format.
    #[error("{path}: {message}")]
    Manifest {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.to_owned(),
        source,
    }
}

/// One column of the schema.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ColumnSpec {
    /// Column name (unit suffixed).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// What it is.
    pub description: String,
}

/// One episode's entry in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeEntry {
    /// File name inside the dataset directory.
    pub file: String,
    /// Rows (ticks).
    pub rows: usize,
    /// Metronome (commanded) frequency \[Hz\].
    pub freq_cmd_hz: f64,
    /// Paper height \[m\].
    pub height_m: f64,
    /// Seed of the simulation and the operator.
    pub seed: u64,
    /// Frequency label: FFT peak of θ_s1 \[Hz\].
    pub label_freq_hz: f64,
    /// Anything else worth keeping per episode (metrics).
    #[serde(default)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Version of the software that wrote it.
    pub software_version: String,
    /// Sample rate of every column \[Hz\].
    pub sample_rate_hz: f64,
    /// Columns, in file order.
    pub schema: Vec<ColumnSpec>,
    /// How the data was made (scenario, operator, device), free-form.
    pub scenario: serde_json::Value,
    /// The finished episodes.
    pub episodes: Vec<EpisodeEntry>,
}

/// Manifest `extra` key naming where an episode came from; `simbench augment` writes
/// [`REPLAY_SOURCE`] there for the replays it adds (the person's demonstrations do not
/// carry the key).
pub const SOURCE_KEY: &str = "source";
/// [`SOURCE_KEY`]'s value for an episode replayed on the slave, not demonstrated.
pub const REPLAY_SOURCE: &str = "replay";

impl EpisodeEntry {
    /// Whether this episode is a replay on the slave (`simbench augment`), not one of the
    /// person's demonstrations.
    pub fn is_replay(&self) -> bool {
        self.extra.get(SOURCE_KEY).and_then(|v| v.as_str()) == Some(REPLAY_SOURCE)
    }
}

impl Manifest {
    /// The range of the person's frequency labels \[Hz\], replays left out (`None`
    /// without a demonstration).
    pub fn demonstrated_label_range_hz(&self) -> Option<[f64; 2]> {
        self.episodes
            .iter()
            .filter(|e| !e.is_replay())
            .map(|e| e.label_freq_hz)
            .fold(None, |acc, f| match acc {
                None => Some([f, f]),
                Some([lo, hi]) => Some([lo.min(f), hi.max(f)]),
            })
    }

    /// Reads and checks `DIR/manifest.json`.
    pub fn load(dir: &Path) -> Result<Self, DatasetError> {
        let path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let m: Self = serde_json::from_str(&text).map_err(|e| DatasetError::Manifest {
            path: path.clone(),
            message: format!("not a valid manifest: {e}"),
        })?;
        if m.format != FORMAT || m.format_version != FORMAT_VERSION {
            return Err(DatasetError::Manifest {
                path,
                message: format!(
                    "format {} v{}, expected {FORMAT} v{FORMAT_VERSION}",
                    m.format, m.format_version
                ),
            });
        }
        m.check_entries(&path)?;
        Ok(m)
    }

    /// Every episode file is named once and lies inside the dataset directory (a plain
    /// `NAME.parquet`, no directory part, no `..`, not absolute), and its labels are
    /// physical: a positive frequency label and command, a positive height.
    fn check_entries(&self, path: &Path) -> Result<(), DatasetError> {
        let bad = |message: String| DatasetError::Manifest {
            path: path.to_owned(),
            message,
        };
        let mut seen = std::collections::HashSet::new();
        for e in &self.episodes {
            let plain = Path::new(&e.file)
                .file_name()
                .is_some_and(|name| name == e.file.as_str());
            if !plain || !e.file.ends_with(".parquet") {
                return Err(bad(format!(
                    "episode file `{}`: expected a file name inside the dataset (NAME.parquet)",
                    e.file
                )));
            }
            if !seen.insert(e.file.as_str()) {
                return Err(bad(format!("episode file `{}` is listed twice", e.file)));
            }
            // the labels every reader (training, plots) takes from the manifest
            for (key, value, max) in [
                ("label_freq_hz", e.label_freq_hz, 10.0),
                ("freq_cmd_hz", e.freq_cmd_hz, 10.0),
                ("height_m", e.height_m, 1.0),
            ] {
                if !(value > 0.0 && value <= max) {
                    return Err(bad(format!(
                        "episode `{}`: {key} = {value}: expected a value in (0, {max}]",
                        e.file
                    )));
                }
            }
        }
        Ok(())
    }

    /// Reads the episode of `entry` from the dataset in `dir` and checks that it holds
    /// the rows the manifest says.
    pub fn read_episode(dir: &Path, entry: &EpisodeEntry) -> Result<Episode, DatasetError> {
        let path = dir.join(&entry.file);
        verify_checksum(dir, &entry.file)?;
        let episode = Episode::read(&path)?;
        if episode.rows() != entry.rows {
            return Err(DatasetError::Parquet {
                path,
                message: format!(
                    "{} rows, but the manifest says {}",
                    episode.rows(),
                    entry.rows
                ),
            });
        }
        Ok(episode)
    }
}

/// The episodes' SHA-256 checksums, in `sha256sum`'s format (`sha256sum -c SHA256SUMS`
/// checks a dataset by hand). Beside the manifest rather than in it, so the dataset's
/// [`fingerprint`] is what it was before checksums existed; a dataset written before
/// then has no such file and loads unchecked.
pub const CHECKSUMS_FILE: &str = "SHA256SUMS";
const CHECKSUMS_PARTIAL: &str = "SHA256SUMS.partial";

/// SHA-256 (hex) of the file at `path`.
fn sha256_file(path: &Path) -> Result<String, DatasetError> {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    let mut f = File::open(path).map_err(io(path))?;
    std::io::copy(&mut f, &mut hasher).map_err(io(path))?;
    Ok(format!("{:x}", hasher.finalize()))
}

/// Checks episode `file` of the dataset in `dir` against its checksum, if the dataset
/// has a checksum file.
fn verify_checksum(dir: &Path, file: &str) -> Result<(), DatasetError> {
    let sums = dir.join(CHECKSUMS_FILE);
    let text = match std::fs::read_to_string(&sums) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(&sums)(e)),
    };
    let expected = text.lines().find_map(|l| {
        let (sha, name) = l.split_once("  ")?;
        (name == file).then_some(sha)
    });
    let path = dir.join(file);
    let Some(expected) = expected else {
        return Err(DatasetError::Manifest {
            path: sums,
            message: format!("no checksum for {file}, which the manifest lists"),
        });
    };
    let found = sha256_file(&path)?;
    if found != expected {
        return Err(DatasetError::Parquet {
            path,
            message: format!(
                "checksum mismatch: SHA-256 {found}, expected {expected} ({CHECKSUMS_FILE}): the episode was changed or damaged after it was written"
            ),
        });
    }
    Ok(())
}

/// SHA-256 (hex) of `manifest.json` and every episode file in manifest order: two
/// datasets with the same fingerprint hold the same bytes.
pub fn fingerprint(dir: &Path) -> Result<String, DatasetError> {
    use sha2::{Digest, Sha256};
    let manifest = Manifest::load(dir)?;
    let mut hasher = Sha256::new();
    let path = dir.join("manifest.json");
    hasher.update(std::fs::read(&path).map_err(io(&path))?);
    for e in &manifest.episodes {
        let path = dir.join(&e.file);
        let mut f = File::open(&path).map_err(io(&path))?;
        std::io::copy(&mut f, &mut hasher).map_err(io(&path))?;
    }
    Ok(format!("{:x}", hasher.finalize()))
}

/// An episode's columns, all `f64`, equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Episode {
    /// Column names in order.
    pub names: Vec<String>,
    /// Column values.
    pub columns: Vec<Vec<f64>>,
}

impl Episode {
    /// An empty episode with these columns.
    pub fn with_columns(names: &[String]) -> Self {
        Self {
            names: names.to_vec(),
            columns: vec![Vec::new(); names.len()],
        }
    }

    /// Appends one row (must have one value per column).
    pub fn push_row(&mut self, row: &[f64]) {
        for (col, v) in self.columns.iter_mut().zip(row) {
            col.push(*v);
        }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Writes the episode to `path` atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<(), DatasetError> {
        let pq = |message: String| DatasetError::Parquet {
            path: path.to_owned(),
            message,
        };
        let fields: String = self
            .names
            .iter()
            .map(|n| format!("REQUIRED DOUBLE {n}; "))
            .collect();
        let schema = Arc::new(
            parse_message_type(&format!("message episode {{ {fields}}}"))
                .map_err(|e| pq(e.to_string()))?,
        );
        let props = Arc::new(
            WriterProperties::builder()
                .set_compression(Compression::SNAPPY)
                .build(),
        );
        let tmp = path.with_extension("parquet.partial");
        let file = File::create(&tmp).map_err(io(&tmp))?;
        let mut writer =
            SerializedFileWriter::new(file, schema, props).map_err(|e| pq(e.to_string()))?;
        let mut group = writer.next_row_group().map_err(|e| pq(e.to_string()))?;
        let mut i = 0;
        while let Some(mut col) = group.next_column().map_err(|e| pq(e.to_string()))? {
            col.typed::<DoubleType>()
                .write_batch(&self.columns[i], None, None)
                .map_err(|e| pq(e.to_string()))?;
            col.close().map_err(|e| pq(e.to_string()))?;
            i += 1;
        }
        group.close().map_err(|e| pq(e.to_string()))?;
        let file = writer.into_inner().map_err(|e| pq(e.to_string()))?;
        file.sync_all().map_err(io(&tmp))?;
        std::fs::rename(&tmp, path).map_err(io(path))
    }

    /// Reads an episode, checking that every column is a required `DOUBLE` and all
    /// have the same length with finite values.
    pub fn read(path: &Path) -> Result<Self, DatasetError> {
        let pq = |message: String| DatasetError::Parquet {
            path: path.to_owned(),
            message,
        };
        let file = File::open(path).map_err(io(path))?;
        let reader = SerializedFileReader::new(file)
            .map_err(|e| pq(format!("not a readable Parquet file ({e})")))?;
        let meta = reader.metadata();
        let schema = meta.file_metadata().schema_descr();
        let names: Vec<String> = schema
            .columns()
            .iter()
            .map(|c| c.name().to_owned())
            .collect();
        let mut columns = vec![Vec::new(); names.len()];
        for g in 0..meta.num_row_groups() {
            let group = reader.get_row_group(g).map_err(|e| pq(e.to_string()))?;
            let rows = meta.row_group(g).num_rows() as usize;
            for (c, out) in columns.iter_mut().enumerate() {
                match group.get_column_reader(c).map_err(|e| pq(e.to_string()))? {
                    ColumnReader::DoubleColumnReader(mut r) => {
                        let mut values = Vec::with_capacity(rows);
                        let mut read = 0;
                        while read < rows {
                            let (records, _, _) = r
                                .read_records(rows - read, None, None, &mut values)
                                .map_err(|e| pq(e.to_string()))?;
                            if records == 0 {
                                break;
                            }
                            read += records;
                        }
                        out.extend(values);
                    }
                    _ => return Err(pq(format!("column `{}` is not DOUBLE", names[c]))),
                }
            }
        }
        let rows = columns.first().map_or(0, Vec::len);
        for (name, col) in names.iter().zip(&columns) {
            if col.len() != rows {
                return Err(pq(format!(
                    "column `{name}` has {} rows, expected {rows}",
                    col.len()
                )));
            }
            if let Some(k) = col.iter().position(|v| !v.is_finite()) {
                return Err(pq(format!(
                    "column `{name}` holds a non-finite value at row {k}"
                )));
            }
        }
        Ok(Self { names, columns })
    }
}

/// Writes a dataset directory episode by episode.
#[derive(Debug)]
pub struct DatasetWriter {
    dir: PathBuf,
    manifest: Manifest,
    /// SHA-256 (hex) of each episode file written, by file name.
    checksums: std::collections::BTreeMap<String, String>,
}

impl DatasetWriter {
    /// Creates `dir` for a new dataset. Refuses a directory that exists and is not empty
    /// unless `force`, in which case its previous dataset files are removed.
    pub fn create(dir: &Path, manifest: Manifest, force: bool) -> Result<Self, DatasetError> {
        if dir.exists() {
            let mut entries = std::fs::read_dir(dir).map_err(io(dir))?;
            if entries.next().is_some() {
                if !force {
                    return Err(DatasetError::Exists(dir.to_owned()));
                }
                for entry in std::fs::read_dir(dir).map_err(io(dir))? {
                    let path = entry.map_err(io(dir))?.path();
                    let ours = path
                        .extension()
                        .is_some_and(|e| e == "parquet" || e == "partial")
                        || path.file_name().is_some_and(|n| {
                            n == "manifest.json"
                                || n == "manifest.json.partial"
                                || n == CHECKSUMS_FILE
                                || n == CHECKSUMS_PARTIAL
                        });
                    if ours {
                        std::fs::remove_file(&path).map_err(io(&path))?;
                    }
                }
            }
        }
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let writer = Self {
            dir: dir.to_owned(),
            manifest,
            checksums: Default::default(),
        };
        writer.write_manifest()?;
        Ok(writer)
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Adds a finished episode: writes its file, then the manifest that lists it.
    pub fn add(&mut self, episode: &Episode, mut entry: EpisodeEntry) -> Result<(), DatasetError> {
        entry.rows = episode.rows();
        let path = self.dir.join(&entry.file);
        episode.write(&path)?;
        // the checksum is on disk before the manifest lists the episode
        self.checksums
            .insert(entry.file.clone(), sha256_file(&path)?);
        self.write_checksums()?;
        self.manifest.episodes.push(entry);
        self.manifest.episodes.sort_by(|a, b| a.file.cmp(&b.file));
        self.write_manifest()
    }

    fn write_checksums(&self) -> Result<(), DatasetError> {
        let text: String = self
            .checksums
            .iter()
            .map(|(file, sha)| format!("{sha}  {file}\n"))
            .collect();
        let tmp = self.dir.join(CHECKSUMS_PARTIAL);
        std::fs::write(&tmp, text).map_err(io(&tmp))?;
        let path = self.dir.join(CHECKSUMS_FILE);
        std::fs::rename(&tmp, &path).map_err(io(&path))
    }

    fn write_manifest(&self) -> Result<(), DatasetError> {
        let path = self.dir.join("manifest.json");
        let tmp = self.dir.join("manifest.json.partial");
        let text =
            serde_json::to_string_pretty(&self.manifest).map_err(|e| DatasetError::Manifest {
                path: path.clone(),
                message: e.to_string(),
            })?;
        std::fs::write(&tmp, text).map_err(io(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(io(&path))
    }

    /// The manifest as written so far.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("simbench-ds-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn manifest() -> Manifest {
        Manifest {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            software_version: "test".into(),
            sample_rate_hz: 1000.0,
            schema: vec![],
            scenario: serde_json::Value::Null,
            episodes: vec![],
        }
    }

    #[test]
    fn episodes_round_trip_bit_for_bit_and_the_manifest_lists_them() {
        let dir = temp("rt");
        let mut w = DatasetWriter::create(&dir, manifest(), false).expect("create");
        let names = vec!["time_s".to_owned(), "x_rad".to_owned()];
        let mut ep = Episode::with_columns(&names);
        for k in 0..5000 {
            ep.push_row(&[k as f64 * 1e-3, (k as f64 * 0.01).sin() * 1e-7 + 1.0 / 3.0]);
        }
        let entry = EpisodeEntry {
            file: "episode_000.parquet".into(),
            rows: 0,
            freq_cmd_hz: 1.0,
            height_m: 0.056,
            seed: 1,
            label_freq_hz: 1.01,
            extra: BTreeMap::new(),
        };
        w.add(&ep, entry).expect("add");
        let back = Episode::read(&dir.join("episode_000.parquet")).expect("read");
        assert_eq!(back, ep);
        let m = Manifest::load(&dir).expect("manifest");
        assert_eq!(m.episodes.len(), 1);
        assert_eq!(m.episodes[0].rows, 5000);
        // an existing dataset is refused unless forced
        assert!(matches!(
            DatasetWriter::create(&dir, manifest(), false),
            Err(DatasetError::Exists(_))
        ));
        DatasetWriter::create(&dir, manifest(), true).expect("forced");
        assert!(!dir.join("episode_000.parquet").exists());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_corrupt_or_truncated_file_is_a_clear_error() {
        let dir = temp("corrupt");
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("e.parquet");
        std::fs::write(&path, b"PAR1 this is not parquet").expect("write");
        let err = Episode::read(&path).expect_err("corrupt").to_string();
        assert!(
            err.contains("e.parquet") && err.contains("Parquet"),
            "{err}"
        );
        let mut ep = Episode::with_columns(&["a".to_owned()]);
        ep.push_row(&[1.0]);
        ep.write(&path).expect("write");
        let bytes = std::fs::read(&path).expect("read");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("truncate");
        assert!(Episode::read(&path).is_err());
        std::fs::write(dir.join("manifest.json"), "{\"format\": 3}").expect("write");
        assert!(Manifest::load(&dir)
            .expect_err("bad manifest")
            .to_string()
            .contains("manifest.json"));
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A new dataset in `temp(name)` holding one ten-row episode, `episode_000.parquet`.
    fn one_episode(name: &str) -> (PathBuf, Episode) {
        let dir = temp(name);
        let mut w = DatasetWriter::create(&dir, manifest(), false).expect("create");
        let mut ep = Episode::with_columns(&["time_s".to_owned()]);
        for k in 0..10 {
            ep.push_row(&[k as f64 * 1e-3]);
        }
        let entry = EpisodeEntry {
            file: "episode_000.parquet".into(),
            rows: 0,
            freq_cmd_hz: 1.0,
            height_m: 0.056,
            seed: 1,
            label_freq_hz: 1.0,
            extra: BTreeMap::new(),
        };
        w.add(&ep, entry).expect("add");
        (dir, ep)
    }

    #[test]
    fn a_manifest_names_each_episode_once_inside_the_dataset_with_its_rows() {
        let (dir, ep) = one_episode("entries");
        let good = Manifest::load(&dir).expect("manifest");
        assert_eq!(
            Manifest::read_episode(&dir, &good.episodes[0]).expect("episode"),
            ep
        );
        let write = |m: &Manifest| {
            std::fs::write(
                dir.join("manifest.json"),
                serde_json::to_string(m).expect("json"),
            )
            .expect("write")
        };
        for (file, expected) in [
            (
                "../elsewhere.parquet",
                "expected a file name inside the dataset",
            ),
            (
                "/tmp/elsewhere.parquet",
                "expected a file name inside the dataset",
            ),
            (
                "sub/episode_000.parquet",
                "expected a file name inside the dataset",
            ),
            ("..", "expected a file name inside the dataset"),
            ("episode_000.csv", "expected a file name inside the dataset"),
        ] {
            let mut m = good.clone();
            m.episodes[0].file = file.into();
            write(&m);
            let err = Manifest::load(&dir).expect_err(file).to_string();
            assert!(err.contains(file) && err.contains(expected), "{err}");
        }
        let mut twice = good.clone();
        twice.episodes.push(twice.episodes[0].clone());
        write(&twice);
        let err = Manifest::load(&dir).expect_err("twice").to_string();
        assert!(err.contains("listed twice"), "{err}");
        let mut rows = good.clone();
        rows.episodes[0].rows = 11;
        let err = Manifest::read_episode(&dir, &rows.episodes[0])
            .expect_err("rows")
            .to_string();
        assert!(err.contains("10 rows, but the manifest says 11"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn an_episode_changed_after_it_was_written_fails_its_checksum() {
        let (dir, ep) = one_episode("checksum");
        let sums = std::fs::read_to_string(dir.join(CHECKSUMS_FILE)).expect("checksums");
        assert!(sums.ends_with("  episode_000.parquet\n"), "{sums}");
        let m = Manifest::load(&dir).expect("manifest");
        // a value rewritten in place: still valid Parquet of the same rows, other data
        let mut other = ep.clone();
        other.columns[0][3] = 0.5;
        other
            .write(&dir.join("episode_000.parquet"))
            .expect("rewrite");
        assert_eq!(
            Episode::read(&dir.join("episode_000.parquet")).expect("read"),
            other
        );
        let err = Manifest::read_episode(&dir, &m.episodes[0])
            .expect_err("changed")
            .to_string();
        assert!(
            err.contains("episode_000.parquet") && err.contains("checksum mismatch"),
            "{err}"
        );
        // an episode the checksum file does not know
        std::fs::write(dir.join(CHECKSUMS_FILE), "").expect("empty sums");
        let err = Manifest::read_episode(&dir, &m.episodes[0])
            .expect_err("unlisted")
            .to_string();
        assert!(err.contains("no checksum for episode_000.parquet"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
