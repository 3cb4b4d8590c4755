//! The tire's triangle mesh: the radius function sampled on a tensor grid
//! that contains every feature edge (module doc of [`crate::tire`], "Mesh").

use std::f64::consts::{PI, TAU};

use crate::scene::{MaterialId, Mesh};

use super::*;

impl TireGeometry {
    /// Profile rows from the left rim over the tread to the right rim.
    fn profile_rows(&self) -> Vec<Row> {
        let p = &self.params;
        let half = p.tread_width_mm / 2.0;
        // Tread feature points (y, copies).
        let mut feats: Vec<(f64, u8)> = vec![(-half, 1), (half, 1)];
        let steps_at_walls = p.grooves.draft_deg <= 0.0;
        let rho = p.grooves.fillet_mm;
        let draft = p.grooves.draft_deg.to_radians();
        let lat_ribs = p.lateral.ribs;
        for (gi, g) in self.grooves.iter().enumerate() {
            let c = g.centre_mm;
            for (k, side) in [-1.0_f64, 1.0].into_iter().enumerate() {
                feats.push((g.wall_tops_mm[k], if steps_at_walls { 4 } else { 2 }));
                feats.push((c + side * g.fillet_start_mm, 1));
                if !steps_at_walls {
                    feats.push((c + side * g.fillet_end_mm, 1));
                }
                let arc = 0.5 * PI - draft;
                for j in 1..FILLET_SEGMENTS {
                    let a = arc * j as f64 / FILLET_SEGMENTS as f64;
                    feats.push((c + side * (g.fillet_start_mm + rho * a.sin()), 1));
                }
                // Kinks on the wall where the TWI tops and lateral floors meet it.
                let mut heights = vec![p.twi.nominal_height_mm];
                heights.extend(
                    self.fills
                        .iter()
                        .filter(|f| f.groove == gi)
                        .map(|f| f.height_mm),
                );
                let outer_wall =
                    (gi == 0 && side < 0.0) || (gi + 1 == self.grooves.len() && side > 0.0);
                if lat_ribs == LateralRibs::All
                    || (lat_ribs == LateralRibs::Shoulders && outer_wall)
                {
                    // The lateral floor lies `new_depth − lateral depth` above the groove floor.
                    heights.push(p.new_depth_mm - p.lateral.depth_mm);
                }
                for h in heights {
                    if let Some(s) = self.wall_offset_at_height(g, h) {
                        feats.push((c + side * s, 2));
                    }
                }
            }
            feats.push((c, 1));
        }
        feats.retain(|&(y, _)| y.abs() <= half);
        feats.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Fill long gaps (ribs) with single samples.
        let mut ys: Vec<(f64, u8)> = Vec::new();
        for (i, &(y, n)) in feats.iter().enumerate() {
            if let Some(&(prev, _)) = ys.last() {
                let gap: f64 = y - prev;
                let extra = (gap / RIB_ROW_SPACING_MM).ceil() as usize;
                for j in 1..extra {
                    ys.push((prev + gap * j as f64 / extra as f64, 1));
                }
                if gap <= 0.0 && i > 0 {
                    // Coincident features: keep the larger copy count.
                    if let Some(last) = ys.last_mut() {
                        last.1 = last.1.max(n);
                    }
                    continue;
                }
            }
            ys.push((y, n));
        }
        let mut rows = Vec::new();
        // Left sidewall and shoulder (y mirrored below).
        let fixed = self.fixed_profile();
        for &(y, r) in fixed.iter().rev() {
            rows.push(Row::Fixed { y: -y, r });
        }
        for (y, n) in ys {
            let sides: &[f64] = match n {
                1 => &[0.0],
                2 => &[-1.0, 1.0],
                _ => &[-1.0, -1.0, 1.0, 1.0],
            };
            for &side in sides {
                // The tread edges are evaluated inside the tread.
                let side = if y <= -half {
                    1.0
                } else if y >= half {
                    -1.0
                } else {
                    side
                };
                rows.push(Row::Tread { y, side });
            }
        }
        for &(y, r) in &fixed {
            rows.push(Row::Fixed { y, r });
        }
        rows
    }

    /// Lateral offset from a groove's centre where its wall is `h` above the
    /// floor, if the wall (not the vertical part) reaches that height.
    pub(super) fn wall_offset_at_height(&self, g: &Groove, h: f64) -> Option<f64> {
        let tan_d = self.params.grooves.draft_deg.to_radians().tan();
        if tan_d <= 0.0
            || h <= g.fillet_end_height_mm
            || g.floor_radius_mm + h >= self.surface_radius(g.centre_mm)
        {
            return None;
        }
        Some(g.fillet_end_mm + (h - g.fillet_end_height_mm) * tan_d)
    }

    /// Right shoulder and sidewall as (y, r) from the tread edge to the rim
    /// flange (the left side is the mirror image).
    fn fixed_profile(&self) -> Vec<(f64, f64)> {
        let p = &self.params;
        let half = p.tread_width_mm / 2.0;
        let rho = p.shoulder_radius_mm;
        let r_edge = self.surface_radius(half);
        let mut pts = Vec::new();
        for j in 0..=SHOULDER_SEGMENTS {
            let a = 0.5 * PI * j as f64 / SHOULDER_SEGMENTS as f64;
            pts.push((half + rho * a.sin(), r_edge - rho + rho * a.cos()));
        }
        let (y_top, r_top) = (half + rho, r_edge - rho);
        let r_rim = self.spec.rim_radius_mm() + RIM_FLANGE_MM;
        let y_rim = 0.45 * self.spec.section_width_mm;
        // Bulge so the widest point reaches the section width.
        let bulge = (0.5 * self.spec.section_width_mm - 0.5 * (y_top + y_rim)).max(0.0);
        for j in 1..=SIDEWALL_SEGMENTS {
            let s = j as f64 / SIDEWALL_SEGMENTS as f64;
            pts.push((
                y_top + (y_rim - y_top) * s + bulge * (PI * s).sin(),
                r_top + (r_rim - r_top) * s,
            ));
        }
        pts
    }

    /// Angular columns (ψ, side) over [0, 2π).
    fn columns(&self) -> Vec<(f64, f64)> {
        let mut feats: Vec<(f64, u8)> = Vec::new();
        let pitch_rad = TAU / self.pitch_count as f64;
        let r_out = self.spec.outer_radius_mm();
        let l = &self.params.lateral;
        let s = &self.params.sipes;
        for k in 0..self.pitch_count {
            let c = k as f64 * pitch_rad;
            if l.ribs != LateralRibs::None {
                let hw = 0.5 * l.width_mm / r_out;
                feats.push((c - hw, 4));
                feats.push((c + hw, 4));
            }
            for j in 0..s.per_pitch {
                let sc = c + pitch_rad * f64::from(j + 1) / f64::from(s.per_pitch + 1);
                let hw = 0.5 * s.width_mm / r_out;
                feats.push((sc - hw, 2));
                feats.push((sc + hw, 2));
            }
        }
        let ramped = self
            .twis
            .iter()
            .map(|t| (t.groove, t.angle_rad, t.length_mm, t.ramp_mm))
            .chain(
                self.fills
                    .iter()
                    .map(|f| (f.groove, f.angle_rad, f.length_mm, f.ramp_mm)),
            );
        for (gi, angle, length, ramp) in ramped {
            let fr = self.grooves[gi].floor_radius_mm;
            let half = 0.5 * length / fr;
            let plateau = (0.5 * length - ramp) / fr;
            for d in [-half, -plateau, plateau, half] {
                feats.push((angle + d, 2));
            }
        }
        let mut feats: Vec<(f64, u8)> = feats
            .into_iter()
            .map(|(a, n)| (a.rem_euclid(TAU), n))
            .collect();
        feats.sort_by(|a, b| a.0.total_cmp(&b.0));
        feats.dedup_by(|b, a| {
            if (b.0 - a.0).abs() < 1e-15 {
                a.1 = a.1.max(b.1);
                true
            } else {
                false
            }
        });
        let max_step = self.max_column_step_rad();
        let mut cols: Vec<(f64, u8)> = Vec::new();
        if feats.is_empty() {
            feats.push((0.0, 1));
        }
        let n = feats.len();
        for i in 0..n {
            let (a, c) = feats[i];
            cols.push((a, c));
            let next = if i + 1 < n {
                feats[i + 1].0
            } else {
                feats[0].0 + TAU
            };
            let gap = next - a;
            let extra = (gap / max_step).ceil() as usize;
            for j in 1..extra {
                cols.push((a + gap * j as f64 / extra as f64, 1));
            }
        }
        let mut out = Vec::new();
        for (a, n) in cols {
            let sides: &[f64] = match n {
                1 => &[0.0],
                2 => &[-1.0, 1.0],
                _ => &[-1.0, -1.0, 1.0, 1.0],
            };
            for &side in sides {
                out.push((a, side));
            }
        }
        out
    }

    /// Largest angular column spacing allowed by the silhouette tolerance:
    /// `R_max·(1 − cos(Δψ/2)) = 0.004 mm`.
    pub fn max_column_step_rad(&self) -> f64 {
        2.0 * (1.0 - SAGITTA_TARGET_MM / self.spec.outer_radius_mm()).acos()
    }

    /// Largest silhouette error of the mesh's angular sampling: the sagitta
    /// `R_max·(1 − cos(Δψ/2))` of the widest gap between columns, mm.
    pub fn max_silhouette_error_mm(&self) -> f64 {
        let cols = self.columns();
        let mut max_gap = 0.0_f64;
        for i in 0..cols.len() {
            let next = if i + 1 < cols.len() {
                cols[i + 1].0
            } else {
                cols[0].0 + TAU
            };
            max_gap = max_gap.max(next - cols[i].0);
        }
        self.spec.outer_radius_mm() * (1.0 - (0.5 * max_gap).cos())
    }

    /// Triangle mesh of the whole tire in the tire frame (mm), counter-
    /// clockwise outward faces, area-weighted vertex normals, per-vertex
    /// materials.
    pub fn mesh(&self) -> Mesh {
        let rows = self.profile_rows();
        let cols = self.columns();
        let (nr, nc) = (rows.len(), cols.len());
        let mut pos: Vec<[f64; 3]> = Vec::with_capacity(nr * nc);
        let mut mesh = Mesh::default();
        mesh.materials.reserve(nr * nc);
        for &(psi, cside) in &cols {
            let (sin_p, cos_p) = psi.sin_cos();
            let psi_eval = psi + cside * EDGE_EPS_RAD;
            for row in &rows {
                let (y, r, m) = match *row {
                    Row::Fixed { y, r } => (y, r, MaterialId::Sidewall),
                    Row::Tread { y, side } => {
                        let (r, m) =
                            self.visible_radius(psi_eval, y + side * EDGE_EPS_MM, TwiMode::On);
                        (y, r, m)
                    }
                };
                pos.push([r * cos_p, y, r * sin_p]);
                mesh.materials.push(m as u8);
            }
        }
        let idx = |c: usize, r: usize| (c * nr + r) as u32;
        let mut normals = vec![[0.0_f64; 3]; pos.len()];
        let mut tri = |a: u32, b: u32, c: u32, mesh: &mut Mesh| {
            let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
            let u = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
            let v = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let area2 = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if area2 < DEGENERATE_AREA2_MM2 {
                return;
            }
            for &i in &[a, b, c] {
                for k in 0..3 {
                    normals[i as usize][k] += n[k];
                }
            }
            mesh.indices.extend_from_slice(&[a, b, c]);
        };
        for ci in 0..nc {
            let cn = (ci + 1) % nc;
            for ri in 0..nr - 1 {
                // ∂row × ∂ψ points outward (module doc), hence this order.
                let (a, b, c, d) = (idx(ci, ri), idx(ci, ri + 1), idx(cn, ri), idx(cn, ri + 1));
                tri(a, b, c, &mut mesh);
                tri(c, b, d, &mut mesh);
            }
        }
        mesh.positions = pos
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
        mesh.normals = normals
            .iter()
            .zip(&pos)
            .map(|(n, p)| {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if len > 0.0 {
                    [
                        (n[0] / len) as f32,
                        (n[1] / len) as f32,
                        (n[2] / len) as f32,
                    ]
                } else {
                    // Only in degenerate triangles: use the radial direction.
                    let rl = (p[0] * p[0] + p[2] * p[2]).sqrt().max(f64::MIN_POSITIVE);
                    [(p[0] / rl) as f32, 0.0, (p[2] / rl) as f32]
                }
            })
            .collect();
        mesh
    }
}

/// One profile row of the mesh grid.
#[derive(Debug, Clone, Copy)]
enum Row {
    /// Tread row evaluated through the radius function, one-sided by `side`.
    Tread { y: f64, side: f64 },
    /// Shoulder or sidewall point independent of ψ.
    Fixed { y: f64, r: f64 },
}
