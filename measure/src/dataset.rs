//! `tireeye measure DIR`: every frame of `DIR/sequences/*/frames/*.{png,jpg,jpeg}`
//! and, for methods that need it (`method = "exact"`), each sequence's
//! `calibration.json` (nothing else is read), measured in parallel with
//! rayon, then one TWI estimate per sequence. A needed calibration that is
//! missing or malformed stops the run before any frame is measured, with
//! an error naming the file and the key. Files that cannot be used (empty,
//! corrupt, a name that is not a frame number, a frame of another size than
//! the sequence's others) and gaps in the frame numbering (one entry per
//! gap) are listed in the results with their reason, warned about on
//! stderr and skipped. Two files with one frame index are an error before
//! anything is measured.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::calibration::Calibration;
use crate::config::MeasureConfig;
use crate::error::MeasureError;
use crate::frame::{FrameMeasurement, Measurer};
use crate::groove::FrameOutline;
use crate::image::{FrameLoader, GrayImage};
use crate::sequence::{
    PassEstimate, SequenceReason, measure_sequence_with, read_on_track, select_track,
};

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
    /// Whether the estimate is at or below the legal limit: the TWI reads
    /// flush with the tread (see [`crate::sequence::SequenceEstimate`]).
    #[serde(default)]
    pub at_legal_limit: bool,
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
    /// Frame indices of valid frames on the track left out because their
    /// floor fit is thin (a path across the open notch; see
    /// [`crate::sequence::SequenceEstimate::thin_floor_frames`]).
    #[serde(default)]
    pub thin_floor_frames: Vec<u64>,
    /// Frame indices of valid frames read from an alternative groove on
    /// the sequence's track (their `dp_px` and groove are that reading;
    /// the groove measured first is among their `alternatives`).
    #[serde(default)]
    pub switched_frames: Vec<u64>,
    /// Frame indices of frames that read no groove on the sequence's
    /// track and were read from their outline at it
    /// ([`crate::sequence::read_on_track`]: the groove closed, or nearly,
    /// over a TWI); their `dp_px` and groove are that reading.
    #[serde(default)]
    pub track_read_frames: Vec<u64>,
    /// Frames (positions in the sequence) from one TWI's dip to the next
    /// where the estimate comes from the passes fitted as one train of
    /// dips (see [`crate::sequence::SequenceEstimate::twi_period_frames`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twi_period_frames: Option<f64>,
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
    /// Writes pretty JSON to `path` atomically and durably
    /// ([`tireeye_fsio::write_atomic`]).
    pub fn write_atomic(&self, path: &Path) -> Result<(), MeasureError> {
        let json = serde_json::to_vec_pretty(self)?;
        tireeye_fsio::write_atomic(path, &json).map_err(|source| MeasureError::Io {
            path: path.to_path_buf(),
            source,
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

/// The entry for the frames missing between indices `before` and
/// `after` (exclusive), `None` when they are consecutive. Its path is the
/// first missing frame's (without extension); its reason names the range.
fn gap_issue(frames_dir: &Path, sequence: &str, before: u64, after: u64) -> Option<FileIssue> {
    let (first, last) = (before.checked_add(1)?, after.checked_sub(1)?);
    if first > last {
        return None;
    }
    let reason = if first == last {
        "missing frame (gap in numbering)".to_owned()
    } else {
        format!(
            "missing frames {first:06} to {last:06} ({} frames, gap in numbering)",
            last - first + 1
        )
    };
    Some(FileIssue {
        path: frames_dir.join(format!("{first:06}")),
        sequence: sequence.to_owned(),
        reason,
    })
}

struct Job {
    seq: usize,
    index: u64,
    path: PathBuf,
}

/// Why a frame file could not be used, without its path (the issue names
/// it once).
fn file_reason(e: &MeasureError) -> String {
    match e {
        MeasureError::Image { message, .. } => format!("cannot decode image: {message}"),
        MeasureError::Io { source, .. } => format!("cannot read: {source}"),
        other => other.to_string(),
    }
}

/// Width and height of a decoded frame, px.
type FrameSize = (usize, usize);

/// Per sequence the frame size most of its decoded frames have (of equally
/// many, the one of the earliest frame); `None` without decoded frames.
/// Frames of another size are another camera's or a corrupt writer's and
/// are reported instead of measured: the method's pixel figures (dp, the
/// TWI height) compare frames of one camera.
fn sequence_sizes<T>(
    jobs: &[Job],
    measured: &[Result<(T, FrameSize), MeasureError>],
    sequences: usize,
) -> Vec<Option<FrameSize>> {
    let mut counts: Vec<Vec<(FrameSize, usize)>> = vec![Vec::new(); sequences];
    for (job, r) in jobs.iter().zip(measured) {
        let Ok((_, size)) = r else { continue };
        let c = &mut counts[job.seq];
        match c.iter_mut().find(|(s, _)| s == size) {
            Some((_, n)) => *n += 1,
            None => c.push((*size, 1)),
        }
    }
    counts
        .into_iter()
        .map(|c| {
            // `max_by_key` keeps the last of equal counts: reversed, the first seen.
            c.into_iter().rev().max_by_key(|&(_, n)| n).map(|(s, _)| s)
        })
        .collect()
}

/// Measures a dataset directory (see the module doc).
///
/// Errors when `dir/sequences` is missing or unreadable, or when two files
/// of a sequence carry one frame index (`000001.png` and `000001.jpg`:
/// which is the frame is unknowable); other problems with single files
/// (undecodable, of another size than the sequence's other frames, gaps in
/// the numbering) are reported in [`Results::file_issues`] and on stderr.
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
        // By index, then name: of two files with one index, the first
        // named is reported first.
        seq_jobs.sort_by(|a, b| a.index.cmp(&b.index).then_with(|| a.path.cmp(&b.path)));
        for pair in seq_jobs.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            if a.index == b.index {
                return Err(MeasureError::DuplicateFrame {
                    index: a.index,
                    first: a.path.clone(),
                    second: b.path.clone(),
                });
            }
            // One entry per gap, however long: a stray frame numbered in
            // the billions is one line, not billions.
            if let Some(issue) = gap_issue(&frames_dir, &id, a.index, b.index) {
                issues.push(issue);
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
    type Measured = ((FrameMeasurement, FrameOutline), FrameSize);
    let measured: Vec<Result<Measured, MeasureError>> = jobs
        .par_iter()
        .map_init(
            || (Measurer::new(), FrameLoader::new(), GrayImage::default()),
            |(m, loader, img), job| {
                let r = loader.load_into(&job.path, img).map(|()| {
                    let measurement = m.measure(img, config);
                    (
                        (measurement, m.outline().clone()),
                        (img.width(), img.height()),
                    )
                });
                bar.inc(1);
                r
            },
        )
        .collect();
    bar.finish_and_clear();
    let sizes = sequence_sizes(&jobs, &measured, ids.len());
    let mut per_seq: Vec<Vec<FrameResult>> = vec![Vec::new(); ids.len()];
    let mut outlines: Vec<Vec<FrameOutline>> = vec![Vec::new(); ids.len()];
    for (job, r) in jobs.iter().zip(measured) {
        match r {
            Ok((_, (w, h))) if sizes[job.seq].is_some_and(|s| s != (w, h)) => {
                let (sw, sh) = sizes[job.seq].unwrap_or_default();
                issues.push(FileIssue {
                    path: job.path.clone(),
                    sequence: ids[job.seq].clone(),
                    reason: format!(
                        "frame is {w}×{h} px, the sequence's other frames are {sw}×{sh} px (not measured with them)"
                    ),
                });
            }
            Ok(((measurement, outline), _)) => {
                per_seq[job.seq].push(FrameResult {
                    index: job.index,
                    file: job
                        .path
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    measurement,
                });
                outlines[job.seq].push(outline);
            }
            Err(e) => issues.push(FileIssue {
                path: job.path.clone(),
                sequence: ids[job.seq].clone(),
                reason: file_reason(&e),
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
        .zip(per_seq.into_iter().zip(outlines))
        .zip(calibrations)
        .map(|((id, (mut frames, outlines)), calibration)| {
            let fm: Vec<FrameMeasurement> = frames.iter().map(|f| f.measurement.clone()).collect();
            // Each frame as read on the sequence's track (the same
            // selection `measure_sequence` makes, so it switches nothing
            // more), and where it reads none there, from its outline at
            // the track (a groove closed over a TWI flush with the tread).
            let (mut fm, switched) = select_track(&fm, config);
            let track_read = read_on_track(&mut fm, &outlines, config);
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
                at_legal_limit: est.at_legal_limit,
                reason: est.reason,
                twi_frames: est.twi_frames.iter().map(|&i| to_index(i)).collect(),
                h_twi_px: est.h_twi_px,
                passes,
                off_track_frames: est.off_track_frames.iter().map(|&i| to_index(i)).collect(),
                thin_floor_frames: est.thin_floor_frames.iter().map(|&i| to_index(i)).collect(),
                switched_frames: switched.iter().map(|&i| to_index(i)).collect(),
                track_read_frames: track_read.iter().map(|&i| to_index(i)).collect(),
                twi_period_frames: est.twi_period_frames,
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
