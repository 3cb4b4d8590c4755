//! Mesh export for other tools (`tireeye export-mesh`): Wavefront OBJ or
//! binary glTF (.glb), chosen by the output's extension.
//!
//! Both keep the mesh's units and frame: millimetres, tire frame (wheel axis
//! +y, z up at wheel angle 0). OBJ has one `usemtl` group per [`MaterialId`]
//! (a triangle takes its first vertex's material). The glb has one primitive
//! per material with a plain PBR base colour, and its node scales mm to
//! metres and turns z-up into glTF's y-up, so viewers show the tire upright
//! at its true size. Files are written to a temporary name in the same
//! folder and renamed, so a crash never leaves a half-written file.

use std::path::Path;

use crate::error::SimError;
use crate::scene::{MATERIAL_COUNT, Mesh};

/// Material names, indexed by [`MaterialId`] value.
const MATERIAL_NAMES: [&str; MATERIAL_COUNT] = [
    "background",
    "tread",
    "groove",
    "twi",
    "sidewall",
    "road",
    "arch",
    "debris",
    "fill",
];
/// Display colours for the glb, linear RGB, indexed by material: dark rubber,
/// the TWI a little lighter so it can be found in a viewer.
const MATERIAL_COLOURS: [[f32; 3]; MATERIAL_COUNT] = [
    [0.0, 0.0, 0.0],
    [0.05, 0.05, 0.05],
    [0.035, 0.035, 0.04],
    [0.2, 0.08, 0.05],
    [0.06, 0.06, 0.06],
    [0.4, 0.4, 0.4],
    [0.1, 0.1, 0.1],
    [0.3, 0.3, 0.3],
    [0.12, 0.1, 0.08],
];
/// glTF chunk and header constants (glTF 2.0 spec, "Binary glTF Layout").
const GLB_MAGIC: u32 = 0x4654_6C67;
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
/// glTF enums: float and unsigned-int components, vertex and index buffers.
const GL_FLOAT: u32 = 5126;
const GL_UNSIGNED_INT: u32 = 5125;
const GL_ARRAY_BUFFER: u32 = 34962;
const GL_ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// Writes `mesh` to `path` as OBJ (`.obj`) or binary glTF (`.glb`).
pub fn export_mesh(mesh: &Mesh, path: &Path) -> Result<(), SimError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = match ext.as_deref() {
        Some("obj") => obj_bytes(mesh),
        Some("glb") => glb_bytes(mesh),
        _ => {
            return Err(SimError::UnknownFormat {
                path: path.to_path_buf(),
            });
        }
    };
    write_atomic(path, &bytes)
}

/// `tireeye export-mesh SCENARIO --out FILE`: the tire of the scenario's
/// first sequence (its draws resolved) written as OBJ or glb.
pub fn export_scenario_tire(scenario: &Path, out: &Path) -> Result<(), SimError> {
    let s = crate::scenario::Scenario::load(scenario)?;
    let model = crate::model::SceneModel::new(&s.sequence(0)?)?;
    export_mesh(&model.tire_mesh(), out)
}

/// Writes `bytes` to a temporary file beside `path` and renames it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    tireeye_fsio::write_atomic(path, bytes).map_err(|source| SimError::Io {
        action: "cannot write",
        path: path.to_path_buf(),
        source,
    })
}

/// Triangles grouped by the material of their first vertex.
fn triangles_by_material(mesh: &Mesh) -> Vec<Vec<u32>> {
    let mut groups = vec![Vec::new(); MATERIAL_COUNT];
    for t in mesh.indices.chunks_exact(3) {
        let m = mesh.materials.get(t[0] as usize).copied().unwrap_or(0) as usize;
        groups[m.min(MATERIAL_COUNT - 1)].extend_from_slice(t);
    }
    groups
}

fn obj_bytes(mesh: &Mesh) -> Vec<u8> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(mesh.positions.len() * 64 + mesh.indices.len() * 12);
    s.push_str("# tireeye tire mesh: millimetres, tire frame (wheel axis +y)\no tire\n");
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for n in &mesh.normals {
        let _ = writeln!(s, "vn {} {} {}", n[0], n[1], n[2]);
    }
    for (m, tris) in triangles_by_material(mesh).iter().enumerate() {
        if tris.is_empty() {
            continue;
        }
        let _ = writeln!(s, "usemtl {}", MATERIAL_NAMES[m]);
        for t in tris.chunks_exact(3) {
            let (a, b, c) = (t[0] + 1, t[1] + 1, t[2] + 1);
            let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
        }
    }
    s.into_bytes()
}

fn glb_bytes(mesh: &Mesh) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, data: &[u8], target: u32| {
        let offset = bin.len();
        bin.extend_from_slice(data);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len(), "target": target}));
        views.len() - 1
    };
    let pos: Vec<u8> = mesh
        .positions
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let nrm: Vec<u8> = mesh
        .normals
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let pv = push_view(&mut bin, &pos, GL_ARRAY_BUFFER);
    let nv = push_view(&mut bin, &nrm, GL_ARRAY_BUFFER);
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &mesh.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if mesh.positions.is_empty() {
        (lo, hi) = ([0.0; 3], [0.0; 3]);
    }
    let n = mesh.positions.len();
    let mut accessors = vec![
        serde_json::json!({"bufferView": pv, "componentType": GL_FLOAT, "count": n, "type": "VEC3", "min": lo, "max": hi}),
        serde_json::json!({"bufferView": nv, "componentType": GL_FLOAT, "count": n, "type": "VEC3"}),
    ];
    let mut primitives = Vec::new();
    let mut materials = Vec::new();
    for (m, tris) in triangles_by_material(mesh).iter().enumerate() {
        if tris.is_empty() {
            continue;
        }
        let idx: Vec<u8> = tris.iter().flat_map(|i| i.to_le_bytes()).collect();
        let iv = push_view(&mut bin, &idx, GL_ELEMENT_ARRAY_BUFFER);
        accessors.push(serde_json::json!({"bufferView": iv, "componentType": GL_UNSIGNED_INT, "count": tris.len(), "type": "SCALAR"}));
        let c = MATERIAL_COLOURS[m];
        materials.push(serde_json::json!({
            "name": MATERIAL_NAMES[m],
            "pbrMetallicRoughness": {"baseColorFactor": [c[0], c[1], c[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9}
        }));
        primitives.push(serde_json::json!({
            "attributes": {"POSITION": 0, "NORMAL": 1},
            "indices": accessors.len() - 1,
            "material": materials.len() - 1
        }));
    }
    let half_sqrt2 = std::f64::consts::FRAC_1_SQRT_2;
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "tireeye export-mesh"},
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
        "materials": materials,
        "meshes": [{"name": "tire", "primitives": primitives}],
        // −90° about x: tire-frame z-up → glTF y-up; mm → m.
        "nodes": [{"name": "tire", "mesh": 0, "scale": [0.001, 0.001, 0.001], "rotation": [-half_sqrt2, 0.0, 0.0, half_sqrt2]}],
        "scenes": [{"nodes": [0]}],
        "scene": 0
    });
    let mut js = json.to_string().into_bytes();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    for w in [
        GLB_MAGIC,
        GLB_VERSION,
        total as u32,
        js.len() as u32,
        CHUNK_JSON,
    ] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;
    use crate::scene::MaterialId;

    fn quad() -> Mesh {
        Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            materials: vec![MaterialId::Tread as u8, 0, 0, MaterialId::Twi as u8],
            indices: vec![0, 1, 2, 3, 0, 2],
        }
    }

    #[test]
    fn obj_round_trips_through_tobj() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tire.obj");
        export_mesh(&quad(), &path).unwrap();
        let (models, _) = tobj::load_obj(
            &path,
            &tobj::LoadOptions {
                triangulate: true,
                ..Default::default()
            },
        )
        .unwrap();
        let tris: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
        assert_eq!(tris, 2);
        // No temp file left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn glb_is_valid_gltf_with_a_primitive_per_material() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tire.glb");
        export_mesh(&quad(), &path).unwrap();
        let (doc, buffers, _) = gltf::import(&path).unwrap();
        let mesh = doc.meshes().next().unwrap();
        assert_eq!(mesh.primitives().count(), 2);
        let mut tris = 0;
        for p in mesh.primitives() {
            let r = p.reader(|b| Some(&buffers[b.index()]));
            assert_eq!(r.read_positions().unwrap().count(), 4);
            tris += r.read_indices().unwrap().into_u32().count() / 3;
        }
        assert_eq!(tris, 2);
    }

    #[test]
    fn setup_i_tire_exports_as_obj() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("tire.obj");
        let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-i.toml");
        export_scenario_tire(&scenario, &out).unwrap();
        let (models, _) = tobj::load_obj(&out, &tobj::LoadOptions::default()).unwrap();
        let verts: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
        assert!(verts > 100_000, "{verts}");
        let e = export_scenario_tire(Path::new("missing.toml"), &out).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains("missing.toml"));
    }

    #[test]
    fn unknown_extension_is_bad_input() {
        let e = export_mesh(&quad(), Path::new("tire.stl")).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains("tire.stl"));
        let e = export_mesh(&quad(), Path::new("/nonexistent-dir/tire.obj")).unwrap_err();
        assert!(matches!(e, SimError::Io { .. }));
    }
}
