//! `tireeye measure DIR`: every frame of `DIR/sequences/*/frames/*.{png,jpg,jpeg}`
//! and, for methods that need it (`method = "exact"`), each sequence's
//! `calibration.json` (nothing else is read), measured in parallel with
//! rayon, then one TWI estimate per sequence. A needed calibration that is
//! missing or malformed stops the run before any frame is measured, with
//! an error naming the file and the key. Files that cannot be used (empty, corrupt, a name
//! that is not a frame number) and gaps in the frame numbering are listed in
//! the results with their reason, warned about on stderr and skipped.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::calibration::Calibration;
use crate::config::MeasureConfig;
use crate::error::MeasureError;
use crate::frame::{FrameMeasurement, Measurer};
use crate::image::{FrameLoader, GrayImage};
use crate::sequence::{PassEstimate, SequenceReason, measure_sequence_with, select_track};

/// Image file extensions read, lower case.
const EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// One frame's entry in `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameResult {
    /// Frame index parsed from the file name (`000012.png` → 12).
    pub index: u64,
    /// File name inside `frames/`.
    pub file: String,
    /// The measurement.
    #[serde(flatten)]
    pub measurement: FrameMeasurement,
}

/// One sequence's entry in `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceResult {
    /// Folder name under `sequences/`, e.g. `"0000"`.
    pub id: String,
    /// Estimated depth in mm, or null with `reason`.
    pub depth_mm: Option<f64>,
    /// The paper's Eq. (3) over the same accepted passes, mm (equal to
    /// `depth_mm` with `method = "paper"`).
    #[serde(default)]
    pub depth_paper_mm: Option<f64>,
    /// Sample standard deviation of the accepted passes' depths, mm
    /// (`None` with fewer than two passes).
    #[serde(default)]
    pub depth_sd_mm: Option<f64>,
    /// Why there is no estimate.
    pub reason: Option<SequenceReason>,
    /// Frame indices (from the file names) of the TWI frames found.
    pub twi_frames: Vec<u64>,
    /// TWI height in pixels (median over accepted passes).
    pub h_twi_px: Option<f64>,
    /// Every TWI pass; `frames` are frame indices from the file names.
    pub passes: Vec<PassEstimate>,
    /// Frame indices of valid frames left out as off the groove's track.
    #[serde(default)]
    pub off_track_frames: Vec<u64>,
    /// Frame indices of valid frames read from an alternative groove on
    /// the sequence's track (their `dp_px` and groove are that reading;
    /// the groove measured first is among their `alternatives`).
    #[serde(default)]
    pub switched_frames: Vec<u64>,
    /// Frames measured, in index order.
    pub frames: Vec<FrameResult>,
}

/// A file that was skipped, or a missing frame.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileIssue {
    /// The file (or the expected frame's folder for a gap).
    pub path: PathBuf,
    /// Sequence id.
    pub sequence: String,
    /// What is wrong.
    pub reason: String,
}

/// Everything `tireeye measure` writes to `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// `"tireeye-measure"`.
    pub tool: String,
    /// Crate version.
    pub version: String,
    /// The configuration used.
    pub config: MeasureConfig,
    /// Sequences in folder-name order.
    pub sequences: Vec<SequenceResult>,
    /// Skipped files and gaps, with reasons.
    pub file_issues: Vec<FileIssue>,
}

impl Results {
    /// Writes pretty JSON to a temp file beside `path`, then renames it over `path`.
    pub fn write_atomic(&self, path: &Path) -> Result<(), MeasureError> {
        let json = serde_json::to_vec_pretty(self)?;
        let file_name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{file_name}.tmp{}", std::process::id()));
        let io = |source| MeasureError::Io {
            path: path.to_path_buf(),
            source,
        };
        std::fs::write(&tmp, json).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
    }
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>, MeasureError> {
    let rd = std::fs::read_dir(dir).map_err(|source| MeasureError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    v.sort();
    Ok(v)
}

struct Job {
    seq: usize,
    index: u64,
    path: PathBuf,
}

/// Measures a dataset directory (see the module doc).
///
/// Errors only when `dir/sequences` is missing or unreadable; problems with
/// single files are reported in [`Results::file_issues`] and on stderr.
pub fn measure_dataset(
    dir: &Path,
    config: &MeasureConfig,
    show_progress: bool,
) -> Result<Results, MeasureError> {
    config.validate()?;
    let seq_root = dir.join("sequences");
    if !seq_root.is_dir() {
        return Err(MeasureError::MissingDir { path: seq_root });
    }
    let mut ids: Vec<String> = Vec::new();
    let mut calibrations: Vec<Option<Calibration>> = Vec::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut issues: Vec<FileIssue> = Vec::new();
    for seq_dir in sorted_entries(&seq_root)? {
        if !seq_dir.is_dir() {
            continue;
        }
        let id = seq_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let s = ids.len();
        ids.push(id.clone());
        calibrations.push(if config.method.needs_calibration() {
            Some(Calibration::load(&Calibration::path_in(&seq_dir))?)
        } else {
            None
        });
        let frames_dir = seq_dir.join("frames");
        let entries = match sorted_entries(&frames_dir) {
            Ok(e) => e,
            Err(e) => {
                issues.push(FileIssue {
                    path: frames_dir,
                    sequence: id,
                    reason: format!("missing frames folder: {e}"),
                });
                continue;
            }
        };
        let mut seq_jobs: Vec<Job> = Vec::new();
        for path in entries {
            let ext = path
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase());
            if !ext.is_some_and(|e| EXTENSIONS.contains(&e.as_str())) || !path.is_file() {
                continue;
            }
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            match stem.parse::<u64>() {
                Ok(index) => seq_jobs.push(Job {
                    seq: s,
                    index,
                    path,
                }),
                Err(_) => issues.push(FileIssue {
                    path,
                    sequence: id.clone(),
                    reason: "file name is not a frame number".into(),
                }),
            }
        }
        seq_jobs.sort_by_key(|j| j.index);
        for pair in seq_jobs.windows(2) {
            for missing in pair[0].index + 1..pair[1].index {
                issues.push(FileIssue {
                    path: frames_dir.join(format!("{missing:06}")),
                    sequence: id.clone(),
                    reason: "missing frame (gap in numbering)".into(),
                });
            }
        }
        jobs.extend(seq_jobs);
    }
    let bar = if show_progress {
        ProgressBar::with_draw_target(Some(jobs.len() as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed} eta {eta}")
    {
        bar.set_style(style);
    }
    let measured: Vec<Result<FrameMeasurement, MeasureError>> = jobs
        .par_iter()
        .map_init(
            || (Measurer::new(), FrameLoader::new(), GrayImage::default()),
            |(m, loader, img), job| {
                let r = loader
                    .load_into(&job.path, img)
                    .map(|()| m.measure(img, config));
                bar.inc(1);
                r
            },
        )
        .collect();
    bar.finish_and_clear();
    let mut per_seq: Vec<Vec<FrameResult>> = vec![Vec::new(); ids.len()];
    for (job, r) in jobs.iter().zip(measured) {
        match r {
            Ok(measurement) => per_seq[job.seq].push(FrameResult {
                index: job.index,
                file: job
                    .path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                measurement,
            }),
            Err(e) => issues.push(FileIssue {
                path: job.path.clone(),
                sequence: ids[job.seq].clone(),
                reason: e.to_string(),
            }),
        }
    }
    for issue in &issues {
        eprintln!(
            "warning: {}: {} (skipped)",
            issue.path.display(),
            issue.reason
        );
    }
    let sequences = ids
        .into_iter()
        .zip(per_seq)
        .zip(calibrations)
        .map(|((id, mut frames), calibration)| {
            let fm: Vec<FrameMeasurement> = frames.iter().map(|f| f.measurement.clone()).collect();
            // Each frame as read on the sequence's track (the same
            // selection `measure_sequence` makes, so it switches nothing more).
            let (fm, switched) = select_track(&fm, config);
            for (f, m) in frames.iter_mut().zip(&fm) {
                f.measurement = m.clone();
            }
            let est = measure_sequence_with(&fm, config, calibration.as_ref());
            let to_index = |pos: usize| frames[pos].index;
            let passes = est
                .passes
                .into_iter()
                .map(|mut p| {
                    p.frames = p.frames.iter().map(|&i| to_index(i) as usize).collect();
                    p.adjacent_frames = p
                        .adjacent_frames
                        .iter()
                        .map(|&i| to_index(i) as usize)
                        .collect();
                    p
                })
                .collect();
            SequenceResult {
                id,
                depth_mm: est.depth_mm,
                depth_paper_mm: est.depth_paper_mm,
                depth_sd_mm: est.depth_sd_mm,
                reason: est.reason,
                twi_frames: est.twi_frames.iter().map(|&i| to_index(i)).collect(),
                h_twi_px: est.h_twi_px,
                passes,
                off_track_frames: est.off_track_frames.iter().map(|&i| to_index(i)).collect(),
                switched_frames: switched.iter().map(|&i| to_index(i)).collect(),
                frames,
            }
        })
        .collect();
    Ok(Results {
        tool: "tireeye-measure".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        config: config.clone(),
        sequences,
        file_issues: issues,
    })
}
