//! What an arm looks like: each link's visual meshes (COLLADA, STL, OBJ) in their colours,
//! simplified to a triangle budget so that a recording stays small, and the collision shapes
//! the physics uses. A link without visuals (none in the URDF, or a visual mesh not found) is
//! drawn from its collision shapes.

use std::sync::{Arc, Mutex};

use tandem_sim::robot::{LinkShape, RobotModel, Triangles, VisualGeometry};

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

/// Every link of `robot`, in `urdf.links` order. Reading and simplifying the meshes takes
/// 0.15 s for the UR5 (0.35 s for the Panda); a process that records many episodes of one
/// robot (`tandem`'s default run, `compare --record-dir`) does it once: the looks are kept by
/// the files they come from.
pub(crate) fn robot_looks(robot: &RobotModel) -> Result<Arc<Vec<LinkLooks>>, RecordError> {
    static SEEN: Mutex<Vec<(String, Arc<Vec<LinkLooks>>)>> = Mutex::new(Vec::new());
    let key = looks_key(robot);
    let seen = |key: &str| {
        let seen = SEEN.lock().unwrap_or_else(|e| e.into_inner());
        seen.iter().find(|(k, _)| k == key).map(|(_, l)| l.clone())
    };
    if let Some(looks) = seen(&key) {
        return Ok(looks);
    }
    let looks = Arc::new(load_looks(robot)?);
    SEEN.lock()
        .unwrap_or_else(|e| e.into_inner())
        .push((key, looks.clone()));
    Ok(looks)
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

fn load_looks(robot: &RobotModel) -> Result<Vec<LinkLooks>, RecordError> {
    robot
        .visuals
        .iter()
        .zip(&robot.shapes)
        .map(|(visuals, shapes)| {
            let mut visual = Vec::new();
            for v in visuals {
                let pieces: Vec<Piece> = match &v.geometry {
                    VisualGeometry::Mesh { file, pose, scale } => {
                        mesh_pieces(file, *scale, v.rgba)?
                            .into_iter()
                            .map(|p| placed(p, |x| pose.transform_point(x.into()).into()))
                            .map(|p| placed_normals(p, |n| pose.rotation * n))
                            .collect()
                    }
                    VisualGeometry::Shape(s) => {
                        shape_piece(s, v.rgba.unwrap_or(DEFAULT_RGBA), true)
                            .into_iter()
                            .collect()
                    }
                };
                visual.extend(pieces);
            }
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
            Ok(LinkLooks {
                visual,
                from_visuals: !shown,
                collision,
            })
        })
        .collect()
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
        let normals = if mesh.normals.len() == vertices.len() {
            mesh.normals.clone()
        } else {
            Vec::new()
        };
        let mut piece = Piece {
            vertices,
            normals,
            faces: mesh.faces.clone(),
            rgba: diffuse.or(urdf_rgba).unwrap_or(DEFAULT_RGBA),
        };
        if piece.normals.is_empty() || scale.iter().any(|s| *s < 0.0) {
            piece.normals = face_normals_at_vertices(&piece.vertices, &piece.faces);
        }
        pieces.push(piece);
    }
    Ok(pieces)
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
    let mut piece = Piece {
        vertices: Vec::with_capacity(faces.len() * 3),
        normals: Vec::new(),
        faces: Vec::with_capacity(faces.len()),
        rgba,
    };
    for f in &faces {
        let base = piece.vertices.len() as u32;
        piece.vertices.extend(f.map(|i| vertices[i as usize]));
        piece.faces.push([base, base + 1, base + 2]);
    }
    piece.normals = face_normals_at_vertices(&piece.vertices, &piece.faces);
    Some(piece)
}

fn placed(mut p: Piece, f: impl Fn([f32; 3]) -> [f32; 3]) -> Piece {
    p.vertices.iter_mut().for_each(|v| *v = f(*v));
    p
}

fn placed_normals(
    mut p: Piece,
    f: impl Fn(rapier3d::math::Vector) -> rapier3d::math::Vector,
) -> Piece {
    p.normals
        .iter_mut()
        .for_each(|n| *n = f((*n).into()).normalize_or_zero().into());
    p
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
    let corners: Vec<[f32; 6]> = p
        .vertices
        .iter()
        .zip(&p.normals)
        .map(|(v, n)| [v[0], v[1], v[2], n[0], n[1], n[2]])
        .collect();
    let indices: Vec<u32> = p.faces.iter().flatten().copied().collect();
    let (count, remap) = meshopt::generate_vertex_remap(&corners, Some(&indices));
    let corners = meshopt::remap_vertex_buffer(&corners, count, &remap);
    let indices = meshopt::remap_index_buffer(Some(&indices), count, &remap);
    set(p, &corners, &indices);
}

fn simplify(p: &mut Piece, triangles: usize) {
    let corners: Vec<[f32; 6]> = p
        .vertices
        .iter()
        .zip(&p.normals)
        .map(|(v, n)| [v[0], v[1], v[2], n[0], n[1], n[2]])
        .collect();
    let indices: Vec<u32> = p.faces.iter().flatten().copied().collect();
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
        let looks = robot_looks(&robot).unwrap();
        let drawn: Vec<&LinkLooks> = looks.iter().filter(|l| l.from_visuals).collect();
        assert_eq!(drawn.len(), 7);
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
}
