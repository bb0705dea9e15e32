//! What an arm looks like: each link's visual meshes (COLLADA, STL, OBJ) in their colours,
//! simplified to a triangle budget so that a recording stays small, and the collision shapes
//! the physics uses. A link without visuals (none in the URDF, or a visual mesh not found) is
//! drawn from its collision shapes.

use std::sync::{Arc, Mutex};

use tandem_sim::robot::{LinkShape, LinkVisual, RobotModel, Triangles, VisualGeometry};

use crate::RecordError;

/// The most triangles a link's visual meshes keep (the UR5's upper arm has 29,000 before it is welded): at the
/// desk's scale a simplified link is indistinguishable, and a recording carries them all.
const LINK_TRIANGLES: usize = 1_000;
/// The simplifier may move the surface this far, m, before it stops short of the budget.
const SIMPLIFY_ERROR_M: f32 = 0.01;
/// The colour of a visual the URDF and the mesh give none, and of collision shapes.
pub(crate) const DEFAULT_RGBA: [f32; 4] = [0.63, 0.67, 0.73, 1.0];

/// A drawable piece: triangles with per-vertex normals, one colour.
pub(crate) struct Piece {
    pub vertices: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub faces: Vec<[u32; 3]>,
    pub rgba: [f32; 4],
}

/// One link: how it looks, and what it collides with.
pub(crate) struct LinkLooks {
    /// How it looks: its visuals, or its collision shapes (flat-shaded) when it has none.
    pub visual: Vec<Piece>,
    pub from_visuals: bool,
    /// Its collision shapes (what the physics uses), in the default colour, without normals;
    /// `None` for a shape with no triangle form.
    pub collision: Vec<Option<Piece>>,
}

/// An arm's looks, and what could not be read (one line per mesh file; its link is drawn
/// from its collision shapes).
pub(crate) struct RobotLooks {
    pub links: Vec<LinkLooks>,
    pub unread: Vec<String>,
}

/// Every link of `robot`, in `urdf.links` order. Reading and simplifying the meshes takes
/// 0.15 s for the UR5 (0.35 s for the Panda); a process that records many episodes of one
/// robot (`tandem`'s default run, `compare --record-dir`) does it once: the looks are kept by
/// the files they come from (the lock is held while loading, so threads recording at once
/// wait for one load).
pub(crate) fn robot_looks(robot: &RobotModel) -> Arc<RobotLooks> {
    static SEEN: Mutex<Vec<(String, Arc<RobotLooks>)>> = Mutex::new(Vec::new());
    let key = looks_key(robot);
    let mut seen = SEEN.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, looks)) = seen.iter().find(|(k, _)| *k == key) {
        return looks.clone();
    }
    let looks = Arc::new(load_looks(robot));
    seen.push((key, looks.clone()));
    looks
}

/// What the looks are made from: the description, and the file every mesh it names was
/// found at (the poses, scales and colours are the description's).
fn looks_key(robot: &RobotModel) -> String {
    let mut key = robot.path.display().to_string();
    for m in &robot.meshes {
        let file = m.resolved.as_ref().map(|r| r.path.display().to_string());
        key += &format!("|{}={file:?}", m.uri);
    }
    key
}

fn load_looks(robot: &RobotModel) -> RobotLooks {
    let mut unread = Vec::new();
    let links = robot
        .visuals
        .iter()
        .zip(&robot.shapes)
        .map(|(visuals, shapes)| {
            let mut visual = match link_visuals(visuals) {
                Ok(pieces) => pieces,
                Err(e) => {
                    unread.push(e.0);
                    Vec::new()
                }
            };
            simplify_link(&mut visual);
            // Without visuals the collision shapes are what the link looks like.
            let shown = visual.is_empty();
            if shown {
                visual = shapes
                    .iter()
                    .filter_map(|s| shape_piece(s, DEFAULT_RGBA, true))
                    .collect();
            }
            let collision = shapes
                .iter()
                .map(|s| shape_piece(s, DEFAULT_RGBA, false))
                .collect();
            LinkLooks {
                visual,
                from_visuals: !shown,
                collision,
            }
        })
        .collect();
    RobotLooks { links, unread }
}

/// A link's visuals as pieces in the link's frame, with normals from their placed faces.
fn link_visuals(visuals: &[LinkVisual]) -> Result<Vec<Piece>, RecordError> {
    let mut pieces = Vec::new();
    for v in visuals {
        match &v.geometry {
            VisualGeometry::Mesh { file, pose, scale } => {
                for p in mesh_pieces(file, *scale, v.rgba)? {
                    // Every face its own corners, so that a corner's normal is its face's side
                    // of a crease (welding joins the corners that agree again).
                    let mut p = unindexed(&p);
                    p.vertices
                        .iter_mut()
                        .for_each(|x| *x = pose.transform_point((*x).into()).into());
                    p.normals = creased_normals(&p.vertices, &p.faces);
                    pieces.push(p);
                }
            }
            VisualGeometry::Shape(s) => {
                pieces.extend(shape_piece(s, v.rgba.unwrap_or(DEFAULT_RGBA), true));
            }
        }
    }
    Ok(pieces)
}

/// A mesh file's pieces, one per material, scaled, in the mesh's own frame. A piece's colour
/// is its material's diffuse colour, else the URDF's, else the default.
fn mesh_pieces(
    file: &std::path::Path,
    scale: [f32; 3],
    urdf_rgba: Option<[f32; 4]>,
) -> Result<Vec<Piece>, RecordError> {
    let bad = |e: &dyn std::fmt::Display| RecordError(format!("{}: {e}", file.display()));
    let bytes = std::fs::read(file).map_err(|e| bad(&e))?;
    let ext = file
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let loader = mesh_loader::Loader::default();
    let scene = match ext.as_str() {
        "dae" => loader.load_collada_from_slice(&bytes, file),
        "stl" => loader.load_stl_from_slice(&bytes, file),
        "obj" => loader.load_obj_from_slice(&bytes, file),
        other => {
            return Err(bad(&format!(
                "unsupported visual mesh format `.{other}` (COLLADA, STL and OBJ are)"
            )))
        }
    }
    .map_err(|e| bad(&e))?;
    // A mirroring scale turns the faces inside out: their winding is flipped back.
    let mirrored = scale.iter().filter(|s| **s < 0.0).count() % 2 == 1;
    let mut pieces = Vec::new();
    for (i, mesh) in scene.meshes.iter().enumerate() {
        if mesh.faces.is_empty() {
            continue;
        }
        let diffuse = scene.materials.get(i).and_then(|m| m.color.diffuse);
        let vertices: Vec<[f32; 3]> = mesh
            .vertices
            .iter()
            .map(|v| [v[0] * scale[0], v[1] * scale[1], v[2] * scale[2]])
            .collect();
        let faces = mesh
            .faces
            .iter()
            .map(|f| if mirrored { [f[0], f[2], f[1]] } else { *f })
            .collect();
        pieces.push(Piece {
            vertices,
            normals: Vec::new(),
            faces,
            rgba: diffuse.or(urdf_rgba).unwrap_or(DEFAULT_RGBA),
        });
    }
    Ok(pieces)
}

fn unindexed(p: &Piece) -> Piece {
    let mut flat = Piece {
        vertices: Vec::with_capacity(p.faces.len() * 3),
        normals: Vec::new(),
        faces: Vec::with_capacity(p.faces.len()),
        rgba: p.rgba,
    };
    for f in &p.faces {
        let base = flat.vertices.len() as u32;
        flat.vertices.extend(f.map(|i| p.vertices[i as usize]));
        flat.faces.push([base, base + 1, base + 2]);
    }
    flat
}

/// A primitive or a hull as a piece (its pose applied). `flat`: every triangle its own
/// corners with the face's normal, so the edges of a box stay sharp when it is shown; else
/// the corners are shared and carry no normals (the hidden collision geometry, kept small).
fn shape_piece(shape: &LinkShape, rgba: [f32; 4], flat: bool) -> Option<Piece> {
    let Triangles { vertices, faces } = shape.triangles()?;
    if !flat {
        return Some(Piece {
            vertices,
            normals: Vec::new(),
            faces,
            rgba,
        });
    }
    let mut piece = unindexed(&Piece {
        vertices,
        normals: Vec::new(),
        faces,
        rgba,
    });
    piece.normals = face_normals_at_vertices(&piece.vertices, &piece.faces);
    Some(piece)
}

/// Area-weighted normals of the faces around each vertex.
fn face_normals_at_vertices(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<[f32; 3]> {
    use rapier3d::math::Vector;
    let mut n = vec![Vector::ZERO; vertices.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| Vector::from(vertices[i as usize]));
        let face = (b - a).cross(c - a);
        for i in f {
            n[*i as usize] += face;
        }
    }
    n.into_iter()
        .map(|v| v.normalize_or_zero().into())
        .collect()
}

/// Normals from the faces, smoothed between faces that meet at less than 45° (a cylinder's
/// side) and kept sharp where they meet at more (its edge with its cap). The file's own
/// normals are not used: mesh-loader moves COLLADA vertices by their nodes' transforms but not
/// the normals, and a scale would bend them.
fn creased_normals(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<[f32; 3]> {
    use rapier3d::math::Vector;
    use std::collections::HashMap;
    let face_n: Vec<Vector> = faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| Vector::from(vertices[i as usize]));
            (b - a).cross(c - a)
        })
        .collect();
    // The faces around each position (corners that coincide share them).
    let mut around: HashMap<[u32; 3], Vec<usize>> = HashMap::new();
    for (k, f) in faces.iter().enumerate() {
        for i in f {
            around
                .entry(vertices[*i as usize].map(f32::to_bits))
                .or_default()
                .push(k);
        }
    }
    let cos_crease = std::f32::consts::FRAC_PI_4.cos();
    let mut normals = vec![[0.0; 3]; vertices.len()];
    for (k, f) in faces.iter().enumerate() {
        let own = face_n[k].normalize_or_zero();
        for i in f {
            let key = vertices[*i as usize].map(f32::to_bits);
            let n: Vector = around[&key]
                .iter()
                .map(|j| face_n[*j])
                .filter(|n| n.normalize_or_zero().dot(own) >= cos_crease)
                .sum();
            normals[*i as usize] = n.normalize_or(own).into();
        }
    }
    normals
}

/// Simplifies a link's pieces to [`LINK_TRIANGLES`] in all, each in proportion to its share,
/// welding corners that share position and normal first (meshes from COLLADA repeat them).
fn simplify_link(pieces: &mut [Piece]) {
    let total: usize = pieces.iter().map(|p| p.faces.len()).sum();
    for p in pieces.iter_mut() {
        weld(p);
        if total > LINK_TRIANGLES {
            let share = (p.faces.len() * LINK_TRIANGLES / total).max(48);
            // (meshopt asserts that the target is no more than there is.)
            if share < p.faces.len() {
                simplify(p, share);
            }
        }
    }
}

/// One vertex per distinct (position, normal).
fn weld(p: &mut Piece) {
    let (corners, indices) = corners(p);
    let (count, remap) = meshopt::generate_vertex_remap(&corners, Some(&indices));
    let corners = meshopt::remap_vertex_buffer(&corners, count, &remap);
    let indices = meshopt::remap_index_buffer(Some(&indices), count, &remap);
    set(p, &corners, &indices);
}

fn simplify(p: &mut Piece, triangles: usize) {
    let (corners, indices) = corners(p);
    let bytes = meshopt::typed_to_bytes(&corners);
    let Ok(adapter) = meshopt::VertexDataAdapter::new(bytes, std::mem::size_of::<[f32; 6]>(), 0)
    else {
        return;
    };
    let mut kept = meshopt::simplify(
        &indices,
        &adapter,
        triangles * 3,
        SIMPLIFY_ERROR_M,
        // Permissive: collapses may cross the seams where corners differ only by normal (at
        // the budget they otherwise hold the mesh at twice its share); Prune: drops specks.
        meshopt::SimplifyOptions::ErrorAbsolute
            | meshopt::SimplifyOptions::Permissive
            | meshopt::SimplifyOptions::Prune,
        None,
    );
    let corners = meshopt::optimize_vertex_fetch(&mut kept, &corners);
    set(p, &corners, &kept);
}

/// The piece's corners as meshoptimizer takes them (position and normal side by side) and its
/// faces as a flat index list; [`set`] is the way back.
fn corners(p: &Piece) -> (Vec<[f32; 6]>, Vec<u32>) {
    let corners = p
        .vertices
        .iter()
        .zip(&p.normals)
        .map(|(v, n)| [v[0], v[1], v[2], n[0], n[1], n[2]])
        .collect();
    (corners, p.faces.iter().flatten().copied().collect())
}

fn set(p: &mut Piece, corners: &[[f32; 6]], indices: &[u32]) {
    p.vertices = corners.iter().map(|c| [c[0], c[1], c[2]]).collect();
    p.normals = corners.iter().map(|c| [c[3], c[4], c[5]]).collect();
    p.faces = indices
        .chunks_exact(3)
        .map(|f| [f[0], f[1], f[2]])
        .collect();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ur5() -> RobotModel {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../robots/ur5/ur_description/urdf/ur5_robot.urdf");
        RobotModel::load(&path, &Default::default()).unwrap()
    }

    /// The UR5's visuals: several colours per link (its blue caps and black rings), within
    /// the budget, and the same size as the collision shapes they dress.
    #[test]
    fn the_ur5_is_drawn_from_its_visual_meshes_within_the_budget() {
        let robot = ur5();
        let looks = robot_looks(&robot);
        assert!(looks.unread.is_empty(), "{:?}", looks.unread);
        let looks = &looks.links;
        let drawn: Vec<&LinkLooks> = looks.iter().filter(|l| l.from_visuals).collect();
        assert_eq!(drawn.len(), 7);
        // The wrist's blue cap, as its COLLADA material has it (not the URDF's light grey).
        let wrist_1 = robot.link_index("wrist_1_link").unwrap();
        assert!(
            looks[wrist_1]
                .visual
                .iter()
                .any(|p| p.rgba == [0.25088, 0.34752, 0.4096, 1.0]),
            "{:?}",
            looks[wrist_1]
                .visual
                .iter()
                .map(|p| p.rgba)
                .collect::<Vec<_>>()
        );
        let mut colours: Vec<[u8; 4]> = Vec::new();
        for (link, l) in looks.iter().enumerate() {
            let triangles: usize = l.visual.iter().map(|p| p.faces.len()).sum();
            assert!(
                triangles <= LINK_TRIANGLES + 48 * l.visual.len(),
                "{triangles}"
            );
            for p in &l.visual {
                assert_eq!(p.vertices.len(), p.normals.len());
                assert!(p
                    .faces
                    .iter()
                    .flatten()
                    .all(|i| (*i as usize) < p.vertices.len()));
                let c = p.rgba.map(|v| (v * 255.0) as u8);
                if !colours.contains(&c) {
                    colours.push(c);
                }
            }
            // The visual mesh and the collision hull span about the same box.
            let extent = |pieces: &mut dyn Iterator<Item = &Piece>| {
                let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
                for v in pieces.flat_map(|p| &p.vertices) {
                    for k in 0..3 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                }
                (lo, hi)
            };
            if !l.from_visuals {
                continue;
            }
            let (vl, vh) = extent(&mut l.visual.iter());
            let (cl, ch) = extent(&mut l.collision.iter().flatten());
            for k in 0..3 {
                assert!(
                    (vl[k] - cl[k]).abs() < 0.02 && (vh[k] - ch[k]).abs() < 0.02,
                    "link {link} axis {k}: visual [{}, {}] collision [{}, {}]",
                    vl[k],
                    vh[k],
                    cl[k],
                    ch[k]
                );
            }
        }
        assert!(colours.len() >= 3, "{colours:?}");
    }

    /// A tetrahedron as ASCII STL (faces wound outward).
    const TETRA: &str = "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 0.1 0\nvertex 0.1 0 0\nendloop\nendfacet\nfacet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0 0.1\nendloop\nendfacet\nfacet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 0.1\nvertex 0 0.1 0\nendloop\nendfacet\nfacet normal 1 1 1\nouter loop\nvertex 0.1 0 0\nvertex 0 0.1 0\nvertex 0 0 0.1\nendloop\nendfacet\nendsolid t\n";

    /// Normals point out of the solid whatever the visual's scale (a mirroring one
    /// included) and origin; a visual mesh that cannot be read leaves its link to its
    /// collision shapes and says so, and the other links are drawn.
    #[test]
    fn normals_point_outward_and_an_unreadable_mesh_falls_back() {
        let dir = std::env::temp_dir().join(format!("tandem-looks-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("t.stl"), TETRA).unwrap();
        std::fs::write(dir.join("t.ply"), "ply\n").unwrap();
        let link = |name: &str, visual: &str| {
            format!(
                r#"<link name="{name}"><visual><origin xyz="0.2 0 0" rpy="0 0.7 0"/><geometry>{visual}</geometry></visual>
                <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>"#
            )
        };
        let urdf = format!(
            r#"<robot name="t">{}{}{}
            <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
            <joint name="j2" type="fixed"><parent link="a"/><child link="c"/></joint></robot>"#,
            link("a", r#"<mesh filename="t.stl" scale="-1 2 1"/>"#),
            link("b", r#"<mesh filename="t.ply"/>"#),
            link("c", r#"<mesh filename="t.stl"/>"#),
        );
        std::fs::write(dir.join("t.urdf"), urdf).unwrap();
        let robot = RobotModel::load(&dir.join("t.urdf"), &Default::default()).unwrap();
        let looks = load_looks(&robot);
        assert_eq!(looks.unread.len(), 1, "{:?}", looks.unread);
        assert!(looks.unread[0].contains("t.ply"), "{:?}", looks.unread);
        let [a, b, c] = [0, 1, 2].map(|i| &looks.links[i]);
        assert!(a.from_visuals && c.from_visuals && !b.from_visuals);
        assert!(!b.visual.is_empty(), "b shows its collision box");
        for l in [a, c] {
            let p = &l.visual[0];
            let n = p.vertices.len() as f32;
            let centre = p.vertices.iter().fold([0.0; 3], |s, v| {
                [s[0] + v[0] / n, s[1] + v[1] / n, s[2] + v[2] / n]
            });
            for f in &p.faces {
                for i in f {
                    let (v, nrm) = (p.vertices[*i as usize], p.normals[*i as usize]);
                    let out: f32 = (0..3).map(|k| (v[k] - centre[k]) * nrm[k]).sum();
                    assert!(out > 0.0, "a normal points into the solid: {v:?} {nrm:?}");
                }
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
