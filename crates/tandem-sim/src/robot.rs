//! Reading a URDF robot description: validation, mesh resolution and loading, and a summary
//! of what was loaded.
//!
//! rapier3d-urdf builds the bodies and joints, but it silently drops a collider whose mesh it
//! cannot load and does not resolve `package://`. So meshes are ours: every collision mesh is
//! found (see [`crate::resolve`]) and loaded here, as its convex hull (as MuJoCo and PyBullet
//! do; far cheaper contacts than triangle meshes), and a collision mesh that cannot be found or
//! read is an error naming the link and the file. A missing visual mesh is a warning: the
//! display falls back to the collision geometry.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use rapier3d::geometry::{MeshConverter, SharedShape};
use rapier3d::math::{Pose, Real, Rotation, Vector};
use urdf_rs::{Geometry, JointType};

use crate::resolve::{resolve, Resolved, SearchPath};

/// What can be wrong with a robot description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    #[error("{path}: {message}")]
    Read { path: PathBuf, message: String },
    #[error("{path}: not a valid URDF: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: joint `{joint}` names {role} link `{link}`, which is not declared")]
    UndeclaredLink {
        path: PathBuf,
        joint: String,
        role: &'static str,
        link: String,
    },
    #[error("{path}: link `{link}` is the child of more than one joint")]
    TwoParents { path: PathBuf, link: String },
    #[error("{path}: the links do not form one tree: {roots} have no parent ({names})")]
    NotOneTree {
        path: PathBuf,
        roots: usize,
        names: String,
    },
    #[error("{path}: link `{link}`: collision mesh `{uri}` not found (searched the package path and the usual fallbacks)")]
    MissingMesh {
        path: PathBuf,
        link: String,
        uri: String,
    },
    #[error("{path}: link `{link}`: collision mesh {file} could not be read: {message}")]
    BadMesh {
        path: PathBuf,
        link: String,
        file: PathBuf,
        message: String,
    },
    #[error("{path}: joint `{joint}` has limits [{lower}, {upper}]: the lower limit must be a number no greater than the upper")]
    BadLimits {
        path: PathBuf,
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("{path}: link `{link}` not found (links: {known})")]
    UnknownLink {
        path: PathBuf,
        link: String,
        known: String,
    },
}

/// Whether a geometry is for contacts or for display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Collision,
    Visual,
}

/// How one mesh reference was resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshReport {
    pub link: String,
    pub role: Role,
    pub uri: String,
    /// `None`: not found (an error for collision meshes, a warning for visual ones).
    pub resolved: Option<Resolved>,
}

/// One joint as the file describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInfo {
    pub name: String,
    /// `revolute`, `continuous`, `prismatic`, `fixed`, `floating`, `planar` or `spherical`.
    pub kind: &'static str,
    pub parent: String,
    pub child: String,
    pub lower: f64,
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); rapier ignores it, the trajectories honour it.
    pub velocity: f64,
    /// Effort limit (N·m or N); 0 when the URDF gives none. The motors are bounded by it.
    pub effort: f64,
    /// The joint this one copies, if it is a `<mimic>` joint.
    pub mimic: Option<String>,
}

impl JointInfo {
    pub fn is_movable(&self) -> bool {
        matches!(self.kind, "revolute" | "continuous" | "prismatic")
    }

    /// The joint's range, `None` when it has none: a continuous joint turns without bound,
    /// whatever its `<limit>` says (a `<limit>` with only effort and velocity reads as 0 to 0).
    pub fn bounds(&self) -> Option<(f64, f64)> {
        (self.kind != "continuous").then_some((self.lower, self.upper))
    }
}

/// A shape attached to a link, in the link's frame.
#[derive(Clone)]
pub struct LinkShape {
    pub pose: Pose,
    pub shape: SharedShape,
}

/// What a link looks like: one `<visual>` element of the URDF, in the link's frame.
#[derive(Clone)]
pub struct LinkVisual {
    pub geometry: VisualGeometry,
    /// The element's material colour, RGBA in 0–1 (a material named without a colour takes
    /// the robot's material of that name); `None`: the URDF gives none.
    pub rgba: Option<[f32; 4]>,
}

/// A visual's geometry: a mesh file (found; read by whoever draws it, the simulation never
/// needs it) or a primitive.
#[derive(Clone)]
pub enum VisualGeometry {
    Mesh {
        file: PathBuf,
        pose: Pose,
        scale: [f32; 3],
    },
    Shape(LinkShape),
}

/// Triangles for drawing: vertices, and faces as indices into them.
pub struct Triangles {
    pub vertices: Vec<[f32; 3]>,
    pub faces: Vec<[u32; 3]>,
}

impl LinkShape {
    /// The shape as triangles in its link's frame (for drawing). `None` for a kind of shape
    /// that has no triangle form here (reported by the caller).
    pub fn triangles(&self) -> Option<Triangles> {
        let s = self.shape.as_ref();
        let (vertices, faces) = if let Some(h) = s.as_convex_polyhedron() {
            h.to_trimesh()
        } else if let Some(c) = s.as_cuboid() {
            c.to_trimesh()
        } else if let Some(b) = s.as_ball() {
            b.to_trimesh(16, 12)
        } else if let Some(c) = s.as_cylinder() {
            c.to_trimesh(24)
        } else if let Some(c) = s.as_capsule() {
            c.to_trimesh(16, 8)
        } else if let Some(m) = s.as_trimesh() {
            (m.vertices().to_vec(), m.indices().to_vec())
        } else {
            return None;
        };
        let vertices = vertices
            .iter()
            .map(|v| self.pose.transform_point(*v).to_array())
            .collect();
        Some(Triangles { vertices, faces })
    }
}

/// A robot description, validated, with its collision shapes loaded.
#[derive(Clone)]
pub struct RobotModel {
    pub name: String,
    pub path: PathBuf,
    /// The description as parsed (mesh URIs untouched).
    pub urdf: urdf_rs::Robot,
    pub joints: Vec<JointInfo>,
    /// Collision shapes per link, in `urdf.links` order.
    pub shapes: Vec<Vec<LinkShape>>,
    /// Visuals per link, in `urdf.links` order. Empty for a link with no `<visual>` or with a
    /// visual mesh that was not found: such a link is drawn from its collision shapes.
    pub visuals: Vec<Vec<LinkVisual>>,
    pub meshes: Vec<MeshReport>,
    /// Links with no `<inertial>` (or a zero mass): their mass comes from their collision
    /// geometry (see `crate::arm::LINK_DENSITY`).
    pub without_inertial: Vec<String>,
    pub warnings: Vec<String>,
    pub root: String,
}

impl std::fmt::Debug for RobotModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotModel")
            .field("name", &self.name)
            .field("joints", &self.joints)
            .finish_non_exhaustive()
    }
}

fn kind(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

pub(crate) fn urdf_pose(p: &urdf_rs::Pose) -> Pose {
    let [x, y, z] = p.xyz.0.map(|v| v as Real);
    let [r, pi, ya] = p.rpy.0.map(|v| v as Real);
    // URDF rpy: roll about X, then pitch about Y, then yaw about Z, in fixed axes.
    Pose::from_parts(
        Vector::new(x, y, z),
        Rotation::from_euler(rapier3d::math::glamx::EulerRot::ZYX, ya, pi, r),
    )
}

impl RobotModel {
    /// Reads, validates and loads the robot at `path`.
    pub fn load(path: &Path, search: &SearchPath) -> Result<RobotModel, RobotError> {
        let path = path.to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|e| RobotError::Read {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let urdf = urdf_rs::read_from_string(&text).map_err(|e| RobotError::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;

        // The links form one tree: every joint names declared links, every link has at most
        // one parent, exactly one link has none.
        let declared: HashSet<&str> = urdf.links.iter().map(|l| l.name.as_str()).collect();
        let mut parent_of: HashMap<&str, &str> = HashMap::new();
        for j in &urdf.joints {
            for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !declared.contains(link.as_str()) {
                    return Err(RobotError::UndeclaredLink {
                        path,
                        joint: j.name.clone(),
                        role,
                        link: link.clone(),
                    });
                }
            }
            if parent_of.insert(&j.child.link, &j.parent.link).is_some() {
                return Err(RobotError::TwoParents {
                    path,
                    link: j.child.link.clone(),
                });
            }
        }
        let roots: Vec<&str> = urdf
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !parent_of.contains_key(l))
            .collect();
        if roots.len() != 1 {
            return Err(RobotError::NotOneTree {
                path,
                roots: roots.len(),
                names: roots.join(", "),
            });
        }
        let root = roots[0].to_string();

        let joints = urdf
            .joints
            .iter()
            .map(|j| JointInfo {
                name: j.name.clone(),
                kind: kind(&j.joint_type),
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                lower: j.limit.lower,
                upper: j.limit.upper,
                velocity: j.limit.velocity,
                effort: j.limit.effort,
                mimic: j.mimic.as_ref().map(|m| m.joint.clone()),
            })
            .collect::<Vec<JointInfo>>();
        // Inverted or NaN bounds would make every clamp to them meaningless (or panic).
        if let Some(j) = joints.iter().find(|j| {
            j.is_movable()
                && j.bounds()
                    .is_some_and(|(lo, hi)| lo.partial_cmp(&hi).is_none_or(|o| o.is_gt()))
        }) {
            return Err(RobotError::BadLimits {
                path: path.clone(),
                joint: j.name.clone(),
                lower: j.lower,
                upper: j.upper,
            });
        }

        let mut meshes = Vec::new();
        let mut warnings = Vec::new();
        // Links whose visual meshes are missing: one warning names them all.
        let mut missing_visual: Vec<String> = Vec::new();
        let mut shapes = Vec::with_capacity(urdf.links.len());
        let mut visuals = Vec::with_capacity(urdf.links.len());
        for link in &urdf.links {
            let mut link_shapes = Vec::new();
            for c in &link.collision {
                let origin = urdf_pose(&c.origin);
                match &c.geometry {
                    Geometry::Mesh { filename, scale } => {
                        let resolved = resolve(filename, &path, search);
                        meshes.push(MeshReport {
                            link: link.name.clone(),
                            role: Role::Collision,
                            uri: filename.clone(),
                            resolved: resolved.clone(),
                        });
                        let Some(found) = resolved else {
                            return Err(RobotError::MissingMesh {
                                path,
                                link: link.name.clone(),
                                uri: filename.clone(),
                            });
                        };
                        let scale = scale.map_or(Vector::ONE, |s| {
                            Vector::new(s.0[0] as Real, s.0[1] as Real, s.0[2] as Real)
                        });
                        let (shape, pose) = load_mesh(&found.path, scale).map_err(|message| {
                            RobotError::BadMesh {
                                path: path.clone(),
                                link: link.name.clone(),
                                file: found.path.clone(),
                                message,
                            }
                        })?;
                        link_shapes.push(LinkShape {
                            pose: origin * pose,
                            shape,
                        });
                    }
                    g => link_shapes.extend(primitive(g).map(|(shape, pose)| LinkShape {
                        pose: origin * pose,
                        shape,
                    })),
                }
            }
            let mut link_visuals = Vec::new();
            for v in &link.visual {
                let origin = urdf_pose(&v.origin);
                let geometry = match &v.geometry {
                    Geometry::Mesh { filename, scale } => {
                        let resolved = resolve(filename, &path, search);
                        meshes.push(MeshReport {
                            link: link.name.clone(),
                            role: Role::Visual,
                            uri: filename.clone(),
                            resolved: resolved.clone(),
                        });
                        let Some(found) = resolved else {
                            if !missing_visual.contains(&link.name) {
                                missing_visual.push(link.name.clone());
                            }
                            continue;
                        };
                        VisualGeometry::Mesh {
                            file: found.path,
                            pose: origin,
                            scale: scale.map_or([1.0; 3], |s| s.0.map(|v| v as f32)),
                        }
                    }
                    g => match primitive(g) {
                        Some((shape, pose)) => VisualGeometry::Shape(LinkShape {
                            pose: origin * pose,
                            shape,
                        }),
                        None => continue,
                    },
                };
                link_visuals.push(LinkVisual {
                    geometry,
                    rgba: material_rgba(v.material.as_ref(), &urdf.materials),
                });
            }
            if missing_visual.contains(&link.name) {
                link_visuals.clear();
            }
            shapes.push(link_shapes);
            visuals.push(link_visuals);
        }
        if !missing_visual.is_empty() {
            warnings.push(format!(
                "visual meshes not found for {} link{} ({}); showing their collision geometry instead",
                missing_visual.len(),
                if missing_visual.len() == 1 { "" } else { "s" },
                missing_visual.join(", ")
            ));
        }
        let without_inertial = urdf
            .links
            .iter()
            .filter(|l| l.inertial.mass.value <= 0.0)
            .map(|l| l.name.clone())
            .collect();
        Ok(RobotModel {
            name: urdf.name.clone(),
            path,
            urdf,
            joints,
            shapes,
            visuals,
            meshes,
            without_inertial,
            warnings,
            root,
        })
    }

    /// Movable joints (revolute, continuous, prismatic), `<mimic>` joints included.
    pub fn dof(&self) -> usize {
        self.joints.iter().filter(|j| j.is_movable()).count()
    }

    /// Links rigidly attached (through fixed joints only) to the child of the last revolute
    /// joint of the longest chain, deepest first: where a tool is usually mounted.
    pub fn end_effector_candidates(&self) -> Vec<String> {
        let parent_joint: HashMap<&str, &JointInfo> =
            self.joints.iter().map(|j| (j.child.as_str(), j)).collect();
        // Revolute joints between the root and each link, and the link's depth.
        let chain = |link: &str| {
            let (mut revolute, mut depth, mut at) = (0, 0, link);
            while let Some(j) = parent_joint.get(at) {
                if matches!(j.kind, "revolute" | "continuous") {
                    revolute += 1;
                }
                depth += 1;
                at = &j.parent;
            }
            (revolute, depth)
        };
        let most = self
            .urdf
            .links
            .iter()
            .map(|l| chain(&l.name).0)
            .max()
            .unwrap_or(0);
        if most == 0 {
            return Vec::new();
        }
        // A candidate: as many revolute joints above it as any link, and none of its own
        // ancestors' joints since the last revolute is movable (no fingers).
        let mut found: Vec<(usize, String)> = self
            .urdf
            .links
            .iter()
            .filter(|l| chain(&l.name).0 == most)
            .filter(|l| {
                let mut at = l.name.as_str();
                while let Some(j) = parent_joint.get(at) {
                    if matches!(j.kind, "revolute" | "continuous") {
                        return true;
                    }
                    if j.is_movable() {
                        return false;
                    }
                    at = &j.parent;
                }
                true
            })
            .map(|l| (chain(&l.name).1, l.name.clone()))
            .collect();
        found.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        found.into_iter().map(|f| f.1).collect()
    }

    pub fn link_index(&self, name: &str) -> Result<usize, RobotError> {
        self.urdf
            .links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| RobotError::UnknownLink {
                path: self.path.clone(),
                link: name.to_string(),
                known: self
                    .urdf
                    .links
                    .iter()
                    .map(|l| l.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Collision meshes loaded (the visual meshes are not loaded, only looked for).
    pub fn meshes_loaded(&self) -> usize {
        self.meshes
            .iter()
            .filter(|m| m.role == Role::Collision && m.resolved.is_some())
            .count()
    }
}

/// A visual's colour: its material's, or the robot's material of the same name.
fn material_rgba(
    material: Option<&urdf_rs::Material>,
    robot_materials: &[urdf_rs::Material],
) -> Option<[f32; 4]> {
    let m = material?;
    let color = m.color.as_ref().or_else(|| {
        robot_materials
            .iter()
            .find(|r| r.name == m.name)
            .and_then(|r| r.color.as_ref())
    })?;
    Some(color.rgba.0.map(|v| v as f32))
}

/// A mesh file's convex hull, scaled. STL and OBJ, whatever the case of the extension.
fn load_mesh(path: &Path, scale: Vector) -> Result<(SharedShape, Pose), String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let loader = mesh_loader::Loader::default();
    let scene = match ext.as_str() {
        "stl" => loader.load_stl_from_slice(&bytes, path),
        "obj" => loader.load_obj_from_slice(&bytes, path),
        other => {
            return Err(format!(
                "unsupported mesh format `.{other}` (STL and OBJ are)"
            ))
        }
    }
    .map_err(|e| e.to_string())?;
    let mut vertices = Vec::new();
    for mesh in &scene.meshes {
        vertices.extend(
            mesh.vertices
                .iter()
                .map(|v| Vector::new(v[0], v[1], v[2]) * scale),
        );
    }
    if vertices.len() < 4 {
        return Err(format!(
            "{} vertices; a solid needs at least 4",
            vertices.len()
        ));
    }
    MeshConverter::ConvexHull
        .convert(vertices, Vec::new())
        .map_err(|e| e.to_string())
}

/// A URDF primitive as a rapier shape (URDF cylinders are along Z, rapier's along Y).
fn primitive(g: &Geometry) -> Option<(SharedShape, Pose)> {
    Some(match g {
        Geometry::Box { size } if size.0.iter().any(|s| *s > 0.0) => (
            SharedShape::cuboid(
                size.0[0] as Real / 2.0,
                size.0[1] as Real / 2.0,
                size.0[2] as Real / 2.0,
            ),
            Pose::IDENTITY,
        ),
        Geometry::Cylinder { radius, length } => (
            SharedShape::cylinder(*length as Real / 2.0, *radius as Real),
            Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        ),
        Geometry::Capsule { radius, length } => (
            SharedShape::capsule_z(*length as Real / 2.0, *radius as Real),
            Pose::IDENTITY,
        ),
        Geometry::Sphere { radius } => (SharedShape::ball(*radius as Real), Pose::IDENTITY),
        _ => return None,
    })
}
