//! Joins a rendered dataset's truth (`truth.json`, `frames.jsonl`) with
//! measure's results into [`SequenceOutcome`]s.
//!
//! Conventions:
//! - A sequence is matched by its folder id (`sequences/NNNN`); the results
//!   must hold exactly the dataset's sequences, each frame of `frames.jsonl`
//!   must have a measured image and vice versa, and `truth.json` must
//!   describe the same sequence as its folder and frames (index, frame
//!   count). Any mismatch is a [`EvalError::Dataset`] (bad input): no
//!   outcome is returned for a partly matching dataset.
//! - A pass of measure ([`PassEstimate`]) becomes a [`TwiPass`] when it was
//!   accepted and has both `dp_px` and `h_twi_px`. Its `twi_frame` is the pass
//!   frame with the lowest measured `dp_px`; its analytic `dp_px_true` is the
//!   mean analytic `dp_px` of the same adjacent frames the method used (the
//!   pass's `adjacent_frames`; for results without them, up to
//!   `twi_adjacent_frames` frames without a TWI on each side), `dp_frame`
//!   the nearest of them; `twi_raise_px_true` is the analytic raise at
//!   `twi_frame`; the TWI's true height is that of the centred groove's TWI
//!   closest to the grazing point (world angle 0) at `twi_frame`.
//! - A pass whose `twi_frame` has no analytic raise (the detector took a dip
//!   without a TWI for one) cannot be decomposed; it is left out of
//!   `passes` and noted in `reason`; the estimate itself is kept.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use tireeye_measure::dataset::{Results, SequenceResult};
use tireeye_measure::sequence::PassEstimate;
use tireeye_measure::{Calibration, Method, reading_angle};
use tireeye_sim::truth::{FrameTruth, SequenceTruth};

use crate::{EvalError, FrameOutcome, SequenceOutcome, TwiPass};

/// One sequence's truth as read from the dataset.
#[derive(Debug, Clone)]
pub struct SequenceTruthFiles {
    /// Folder id, e.g. `0003`.
    pub id: String,
    /// `truth.json`.
    pub truth: SequenceTruth,
    /// `frames.jsonl`, in index order.
    pub frames: Vec<FrameTruth>,
    /// `calibration.json`, where the dataset has one.
    pub calibration: Option<Calibration>,
}

fn dataset_error(path: &Path, message: impl Into<String>) -> EvalError {
    EvalError::Dataset {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads and checks `DIR/sequences/ID/{truth.json,frames.jsonl}`.
pub fn read_sequence_truth(seq_dir: &Path) -> Result<SequenceTruthFiles, EvalError> {
    let id = seq_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let truth_path = seq_dir.join("truth.json");
    let text = std::fs::read_to_string(&truth_path).map_err(|source| EvalError::Io {
        path: truth_path.clone(),
        source,
    })?;
    let truth: SequenceTruth = serde_json::from_str(&text).map_err(|source| EvalError::Json {
        path: truth_path.clone(),
        source,
    })?;
    if id.parse::<usize>().ok() != Some(truth.sequence) {
        return Err(dataset_error(
            &truth_path,
            format!(
                "truth is of sequence {} but lies in folder {id:?}",
                truth.sequence
            ),
        ));
    }
    let frames_path = seq_dir.join("frames.jsonl");
    let text = std::fs::read_to_string(&frames_path).map_err(|source| EvalError::Io {
        path: frames_path.clone(),
        source,
    })?;
    let mut frames = Vec::new();
    for (line_no, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: FrameTruth = serde_json::from_str(line)
            .map_err(|e| dataset_error(&frames_path, format!("line {}: {e}", line_no + 1)))?;
        if f.index != frames.len() {
            return Err(dataset_error(
                &frames_path,
                format!(
                    "line {}: frame index {} where {} was expected",
                    line_no + 1,
                    f.index,
                    frames.len()
                ),
            ));
        }
        frames.push(f);
    }
    let expected = truth.params.motion.frames;
    if frames.len() != expected {
        return Err(dataset_error(
            &frames_path,
            format!(
                "{} frames, truth.json says the sequence has {expected}: the truth does not match its frames",
                frames.len()
            ),
        ));
    }
    let cal_path = Calibration::path_in(seq_dir);
    let calibration = if cal_path.is_file() {
        Some(Calibration::load(&cal_path).map_err(|e| dataset_error(&cal_path, e.to_string()))?)
    } else {
        None
    };
    Ok(SequenceTruthFiles {
        id,
        truth,
        frames,
        calibration,
    })
}

/// Reads every sequence's truth under `dataset/sequences`, in folder order.
pub fn read_dataset_truth(dataset: &Path) -> Result<Vec<SequenceTruthFiles>, EvalError> {
    let root = dataset.join("sequences");
    let rd = std::fs::read_dir(&root).map_err(|source| EvalError::Io {
        path: root.clone(),
        source,
    })?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(dataset_error(&root, "no sequences"));
    }
    dirs.iter().map(|d| read_sequence_truth(d)).collect()
}

/// Sweep variables of a cell label `key=value, key=value` (numeric values
/// only), in label order.
pub fn parse_cell_label(label: &str) -> Vec<(String, f64)> {
    label
        .split(", ")
        .filter_map(|kv| {
            let (k, v) = kv.split_once('=')?;
            Some((k.trim().to_owned(), v.trim().parse::<f64>().ok()?))
        })
        .collect()
}

/// The scalar parameters of a sequence worth plotting against: drawn
/// conditions and the sweep variables (under their dotted keys).
pub fn sequence_params(truth: &SequenceTruth) -> BTreeMap<String, f64> {
    let p = &truth.params;
    let mut m = BTreeMap::from([
        ("depth_mm".to_owned(), truth.depth_mm),
        ("camera_height_mm".to_owned(), p.camera.height_mm),
        ("hfov_deg".to_owned(), p.camera.hfov_deg),
        ("speed_kmh".to_owned(), p.motion.speed_kmh),
        ("twi_pass_at".to_owned(), p.motion.twi_pass_at),
        ("sun_elevation_deg".to_owned(), p.light.sun_elevation_deg),
        ("sun_intensity".to_owned(), p.light.sun_intensity),
        ("ambient".to_owned(), p.light.ambient),
    ]);
    for (k, v) in parse_cell_label(&p.cell_label) {
        m.insert(k, v);
    }
    m
}

/// Median-free mean of finite values.
fn mean(v: &[f64]) -> Option<f64> {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// True height of the centred groove's TWI nearest the grazing point in `frame`.
fn passing_twi_height(truth: &SequenceTruth, frame: &FrameTruth) -> Option<f64> {
    let groove = truth.grooves.get(truth.centred_groove)?;
    let nearest = frame
        .twi_world_deg
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))?
        .0;
    groove.twis.get(nearest).map(|t| t.height_mm)
}

/// Converts one accepted pass; `Err(note)` when it cannot be decomposed.
fn join_pass(
    pass: &PassEstimate,
    result: &SequenceResult,
    truth: &SequenceTruthFiles,
    adjacent_frames: usize,
    method: Method,
) -> Result<Option<TwiPass>, String> {
    let (Some(dp_px_est), Some(h_twi_px_est)) = (pass.dp_px, pass.h_twi_px) else {
        return Ok(None);
    };
    let measured_dp = |i: usize| {
        result
            .frames
            .iter()
            .find(|f| f.index == i as u64)
            .and_then(|f| f.measurement.dp_px)
    };
    let twi_frame = pass
        .frames
        .iter()
        .copied()
        .filter_map(|i| measured_dp(i).map(|d| (i, d)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
        .ok_or("pass without measured frames")?;
    // Positions from results.json: beyond the truth's frames they would
    // bound the walks below by nothing the dataset holds.
    if let Some(bad) = pass
        .frames
        .iter()
        .chain(&pass.adjacent_frames)
        .find(|&&i| i >= truth.frames.len())
    {
        return Err(format!("pass frame {bad} is not in frames.jsonl"));
    }
    let first = *pass.frames.iter().min().ok_or("empty pass")?;
    let last = *pass.frames.iter().max().ok_or("empty pass")?;
    let usable = |i: usize| {
        truth.frames.get(i).is_some_and(|f| !f.flags.twi_in_view) && measured_dp(i).is_some()
    };
    let before: Vec<usize> = (0..first)
        .rev()
        .filter(|&i| usable(i))
        .take(adjacent_frames)
        .collect();
    let after: Vec<usize> = (last + 1..truth.frames.len())
        .filter(|&i| usable(i))
        .take(adjacent_frames)
        .collect();
    // The frames the method says it used; older results without them: the
    // frames without a TWI in view next to the pass.
    let (neighbours, dp_frame) = if pass.adjacent_frames.is_empty() {
        let n: Vec<usize> = before.iter().chain(after.iter()).copied().collect();
        let f = before.first().or(after.first()).copied();
        (n, f)
    } else {
        (
            pass.adjacent_frames.clone(),
            pass.adjacent_frames.first().copied(),
        )
    };
    let dp_frame = dp_frame.ok_or("no frame without a TWI next to the pass")?;
    if neighbours.iter().any(|&i| i >= truth.frames.len()) {
        return Err("an adjacent frame of the pass is not in frames.jsonl".into());
    }
    let dp_px_true = mean(
        &neighbours
            .iter()
            .map(|&i| truth.frames[i].dp_px)
            .collect::<Vec<_>>(),
    )
    .ok_or("no analytic dp next to the pass")?;
    let tf = truth
        .frames
        .get(twi_frame)
        .ok_or_else(|| format!("TWI frame {twi_frame} not in frames.jsonl"))?;
    if tf.twi_raise_px <= 0.0 {
        return Err(format!(
            "pass at frame {twi_frame} has no TWI in the truth (false TWI detection)"
        ));
    }
    let twi_height_true_mm =
        passing_twi_height(&truth.truth, tf).ok_or("no TWI on the centred groove")?;
    let exact = match (method, &truth.calibration) {
        (Method::Exact, Some(cal)) => Some(exact_angles(
            cal,
            result,
            truth,
            &pass.adjacent_frames,
            twi_frame,
        )?),
        (Method::Exact, None) => return Err("exact method without calibration.json".into()),
        (Method::Paper, _) => None,
    };
    Ok(Some(TwiPass {
        dp_frame: dp_frame as u32,
        twi_frame: twi_frame as u32,
        dp_px_est,
        h_twi_px_est,
        dp_px_true,
        twi_raise_px_true: tf.twi_raise_px,
        twi_height_true_mm,
        exact,
    }))
}

/// The grazing-ray angles of a pass (see [`crate::ExactAngles`]): the
/// measured ones as measure reads them ([`reading_angle`], median over the
/// adjacent frames), the analytic ones from `frames.jsonl`'s outline
/// points through the same calibration.
fn exact_angles(
    cal: &Calibration,
    result: &SequenceResult,
    truth: &SequenceTruthFiles,
    adjacent: &[usize],
    twi_frame: usize,
) -> Result<crate::ExactAngles, String> {
    let measured = |i: usize| {
        result
            .frames
            .iter()
            .find(|f| f.index == i as u64)
            .and_then(|f| reading_angle(&f.measurement, cal))
    };
    let analytic = |i: usize| {
        truth.frames.get(i).map(|f| {
            let ([ut, vt], [uf, vf]) = (f.tread_line_px, f.floor_line_px);
            (cal.grazing_angle(uf, vf) - cal.grazing_angle(ut, vt)).abs()
        })
    };
    let mut est: Vec<f64> = adjacent.iter().filter_map(|&i| measured(i)).collect();
    let floor_rad_est = crate::metrics::median(&mut est)
        .ok_or("no measured adjacent frame for the exact angles")?;
    let floor_true: Vec<f64> = adjacent.iter().filter_map(|&i| analytic(i)).collect();
    Ok(crate::ExactAngles {
        outer_radius_mm: cal
            .tire()
            .map(|t| t.outer_radius_mm())
            .ok_or("calibration without a tire size")?,
        floor_rad_est,
        twi_rad_est: measured(twi_frame).ok_or("TWI frame not measured")?,
        floor_rad_true: mean(&floor_true).ok_or("no analytic adjacent frame")?,
        twi_rad_true: analytic(twi_frame).ok_or("TWI frame not in frames.jsonl")?,
    })
}

/// Joins one sequence's truth and result (already matched by id).
pub fn join_sequence(
    scenario: &str,
    truth: &SequenceTruthFiles,
    result: &SequenceResult,
    adjacent_frames: usize,
    method: Method,
) -> Result<SequenceOutcome, EvalError> {
    let seq_path = PathBuf::from("sequences").join(&truth.id);
    let by_index: BTreeMap<u64, &tireeye_measure::dataset::FrameResult> =
        result.frames.iter().map(|f| (f.index, f)).collect();
    if let Some(extra) = by_index.keys().find(|&&i| i as usize >= truth.frames.len()) {
        return Err(dataset_error(
            &seq_path,
            format!(
                "frame {extra} was measured but frames.jsonl has only {} frames",
                truth.frames.len()
            ),
        ));
    }
    let mut frames = Vec::with_capacity(truth.frames.len());
    for f in &truth.frames {
        let r = by_index.get(&(f.index as u64)).ok_or_else(|| {
            dataset_error(
                &seq_path,
                format!(
                    "frame {} is in frames.jsonl but has no measured image",
                    f.index
                ),
            )
        })?;
        frames.push(FrameOutcome {
            index: f.index as u32,
            dp_px_est: r.measurement.dp_px,
            dp_px_true: f.dp_px,
            valid: r.measurement.valid,
            twi_in_view: f.flags.twi_in_view,
            dp_px_perceived: f.perceived_dp_px,
            mm_per_px: None,
        });
    }
    let mut notes: Vec<String> = Vec::new();
    if let Some(reason) = &result.reason {
        notes.push(format!("{reason:?}"));
    }
    let mut passes = Vec::new();
    if result.depth_mm.is_some() {
        for p in result.passes.iter().filter(|p| p.accepted) {
            match join_pass(p, result, truth, adjacent_frames, method) {
                Ok(Some(tp)) => passes.push(tp),
                Ok(None) => {}
                Err(note) => notes.push(note),
            }
        }
    }
    let groove = truth.truth.grooves.get(truth.truth.centred_groove);
    let outcome = SequenceOutcome {
        scenario: scenario.to_owned(),
        cell: (!truth.truth.params.cell_label.is_empty())
            .then(|| truth.truth.params.cell_label.clone()),
        sequence: truth.truth.sequence as u32,
        seed: truth.truth.seed,
        params: sequence_params(&truth.truth),
        true_depth_mm: truth.truth.depth_mm,
        estimate_mm: result.depth_mm,
        paper_estimate_mm: result.depth_paper_mm,
        reason: (!notes.is_empty()).then(|| notes.join("; ")),
        at_legal_limit: result.at_legal_limit,
        twi_heights_true_mm: groove
            .map(|g| g.twis.iter().map(|t| t.height_mm).collect())
            .unwrap_or_default(),
        passes,
        frames,
    };
    outcome.validate()?;
    Ok(outcome)
}

/// Joins a whole dataset: the results must hold exactly its sequences and
/// have no skipped files.
pub fn join_dataset(
    scenario: &str,
    dataset: &Path,
    truth: &[SequenceTruthFiles],
    results: &Results,
) -> Result<Vec<SequenceOutcome>, EvalError> {
    if let Some(issue) = results.file_issues.first() {
        return Err(dataset_error(
            &issue.path,
            format!(
                "{} ({} file problem(s) in the dataset; a report needs every frame)",
                issue.reason,
                results.file_issues.len()
            ),
        ));
    }
    let truth_ids: Vec<&str> = truth.iter().map(|t| t.id.as_str()).collect();
    let result_ids: Vec<&str> = results.sequences.iter().map(|s| s.id.as_str()).collect();
    if truth_ids != result_ids {
        return Err(dataset_error(
            dataset,
            format!(
                "the results are of another dataset: sequences {result_ids:?}, the dataset has {truth_ids:?}"
            ),
        ));
    }
    truth
        .iter()
        .zip(&results.sequences)
        .map(|(t, r)| {
            join_sequence(
                scenario,
                t,
                r,
                results.config.twi_adjacent_frames,
                results.config.method,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_label_numeric_values_in_order() {
        let v =
            parse_cell_label("tire.depth_mm=3.2, camera.height_mm=120, scene.surface=\"gravel\"");
        assert_eq!(
            v,
            vec![
                ("tire.depth_mm".to_owned(), 3.2),
                ("camera.height_mm".to_owned(), 120.0)
            ]
        );
        assert!(parse_cell_label("").is_empty());
    }

    #[test]
    fn mean_skips_non_finite() {
        assert_eq!(mean(&[1.0, f64::NAN, 3.0]), Some(2.0));
        assert_eq!(mean(&[]), None);
    }

    /// A rendered and measured sequence of `tests/fixtures/ci.toml`, with
    /// an estimate from one TWI pass (regenerate: `tireeye render
    /// tests/fixtures/ci.toml --out D --sequences 1`, `tireeye measure D
    /// --out D/results.json`, then copy `sequences/0000/{truth.json,
    /// frames.jsonl}` and `results.json` here).
    const TRUTH: &str = include_str!("testdata/join/truth.json");
    const FRAMES: &str = include_str!("testdata/join/frames.jsonl");
    const RESULTS: &str = include_str!("testdata/join/results.json");

    /// Writes the dataset, reads its truth, joins the results and builds
    /// the report from the outcomes: `Ok` or `Err`, never a panic.
    fn join_texts(truth: &str, frames: &str, results: &str) -> Result<(), EvalError> {
        let dir = tempfile::tempdir().unwrap();
        let seq = dir.path().join("sequences/0000");
        std::fs::create_dir_all(&seq).unwrap();
        std::fs::write(seq.join("truth.json"), truth).unwrap();
        std::fs::write(seq.join("frames.jsonl"), frames).unwrap();
        let truth = read_dataset_truth(dir.path())?;
        let results: Results = serde_json::from_str(results).map_err(|source| EvalError::Json {
            path: "results.json".into(),
            source,
        })?;
        let outcomes = join_dataset("ci", dir.path(), &truth, &results)?;
        let run = crate::report::ScenarioRun {
            name: "ci".into(),
            sweep_keys: Vec::new(),
            outcomes,
            timing: crate::report::Timing::default(),
            split: None,
        };
        let report = crate::report::build_report(std::slice::from_ref(&run))?;
        let _ = crate::report::samples_csv(std::slice::from_ref(&run));
        serde_json::to_string(&report).map_err(|source| EvalError::Json {
            path: "report.json".into(),
            source,
        })?;
        Ok(())
    }

    #[test]
    fn the_fixture_joins() {
        join_texts(TRUTH, FRAMES, RESULTS).unwrap();
    }

    /// Findings of the fuzzing below, kept: a pass frame of u64::MAX in
    /// results.json overflowed `last + 1` (and, as any index past the
    /// sequence, walked from it towards 0 looking for adjacent frames).
    #[test]
    fn fuzz_findings_join() {
        for field in ["frames", "adjacent_frames"] {
            let mut results: serde_json::Value = serde_json::from_str(RESULTS).unwrap();
            let pass = &mut results["sequences"][0]["passes"][0];
            assert!(pass[field].is_array(), "{field}: {pass}");
            pass[field][0] = serde_json::json!(u64::MAX);
            let start = std::time::Instant::now();
            let r = join_texts(TRUTH, FRAMES, &results.to_string());
            assert!(
                start.elapsed().as_secs() < 10,
                "{field}: {:?}",
                start.elapsed()
            );
            r.unwrap();
        }
    }

    /// A JSON value in place of a leaf: wild numbers among them.
    fn leaf() -> impl proptest::strategy::Strategy<Value = serde_json::Value> {
        use proptest::prelude::*;
        use serde_json::json;
        prop_oneof![
            any::<u64>().prop_map(|v| json!(v)),
            any::<i64>().prop_map(|v| json!(v)),
            any::<f64>().prop_map(|v| json!(v)),
            (0u64..40).prop_map(|v| json!(v)),
            (-2.0f64..100.0).prop_map(|v| json!(v)),
            proptest::sample::select(vec![
                json!(null),
                json!(true),
                json!(""),
                json!([]),
                json!({}),
                json!(u64::MAX),
                json!(usize::MAX as f64),
                json!(1e308),
                json!(-1),
                json!(4_000_000_000u64),
            ]),
        ]
    }

    /// `text` (JSON) with `edits` applied, each to the node its index
    /// picks in depth-first order: a leaf replaced, an array cut to its
    /// first elements, an object key removed; or the text cut short.
    fn mutate_json(
        text: &str,
        edits: &[(proptest::sample::Index, u8, serde_json::Value)],
        cut: Option<proptest::sample::Index>,
    ) -> String {
        let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
        for (at, kind, value) in edits {
            let count = count_nodes(&v);
            edit_node(&mut v, at.index(count), *kind, value);
        }
        let mut out = serde_json::to_string(&v).unwrap();
        if let Some(cut) = cut {
            out.truncate(cut.index(out.len() + 1));
        }
        out
    }

    fn count_nodes(v: &serde_json::Value) -> usize {
        1 + match v {
            serde_json::Value::Array(a) => a.iter().map(count_nodes).sum(),
            serde_json::Value::Object(o) => o.values().map(count_nodes).sum(),
            _ => 0,
        }
    }

    /// Applies one edit to the `target`-th node (depth first); returns how
    /// many nodes were passed when it is not within `v`.
    fn edit_node(
        v: &mut serde_json::Value,
        target: usize,
        kind: u8,
        value: &serde_json::Value,
    ) -> usize {
        if target == 0 {
            match v {
                serde_json::Value::Array(a) if kind == 0 => a.truncate(a.len() / 2),
                serde_json::Value::Object(o) if kind == 0 => {
                    if let Some(k) = o.keys().nth(o.len() / 2).cloned() {
                        o.remove(&k);
                    }
                }
                other => *other = value.clone(),
            }
            return usize::MAX;
        }
        let mut passed = 1;
        let children: Vec<&mut serde_json::Value> = match v {
            serde_json::Value::Array(a) => a.iter_mut().collect(),
            serde_json::Value::Object(o) => o.values_mut().collect(),
            _ => Vec::new(),
        };
        for c in children {
            let n = edit_node(c, target - passed, kind, value);
            if n == usize::MAX {
                return usize::MAX;
            }
            passed += n;
        }
        passed
    }

    proptest::proptest! {
        #![proptest_config(crate::fuzz::config(48))]

        /// results.json, truth.json and frames.jsonl with values changed,
        /// keys removed, arrays cut or the text cut short: the join (and
        /// the report from it) is an error or a result, never a panic.
        #[test]
        fn fuzz_join_of_changed_truth_and_results(
            file in 0u8..3,
            edits in proptest::collection::vec(
                (proptest::prelude::any::<proptest::sample::Index>(), 0u8..4, leaf()),
                1..4,
            ),
            cut in proptest::option::weighted(0.2, proptest::prelude::any::<proptest::sample::Index>()),
            line in proptest::prelude::any::<proptest::sample::Index>(),
        ) {
            let (mut truth, mut frames, mut results) =
                (TRUTH.to_owned(), FRAMES.to_owned(), RESULTS.to_owned());
            match file {
                0 => truth = mutate_json(TRUTH, &edits, cut),
                1 => {
                    let mut lines: Vec<String> = FRAMES.lines().map(str::to_owned).collect();
                    let i = line.index(lines.len());
                    lines[i] = mutate_json(&lines[i], &edits, cut);
                    frames = lines.join("\n");
                }
                _ => results = mutate_json(RESULTS, &edits, cut),
            }
            let _ = join_texts(&truth, &frames, &results);
        }
    }
}
