//! Finding the mesh files a URDF names.
//!
//! `package://NAME/rest` is the ROS convention: `rest` inside the package NAME, found on a
//! search path. Ours is the URDF's ancestor folders, then the folders listed in
//! `TANDEM_PACKAGE_PATH` and `ROS_PACKAGE_PATH`; a folder is package NAME when it is called
//! NAME or its `package.xml` says `<name>NAME</name>`, or it holds such a folder.
//!
//! Real files are sloppy, so when that fails the fallbacks common loaders apply are tried
//! (PyBullet strips the `package://` prefix and looks beside the URDF; rerun's importer also
//! looks in the ancestors): `rest`, and `NAME/rest`, relative to the URDF's folder and each of
//! its ancestors; and at every step a file whose name differs only in letter case (`BASE.STL`
//! for `base.stl`). Every mesh reports the rule that found it.

use std::path::{Path, PathBuf};

/// How a mesh file was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rule {
    /// `package://` through the package search path.
    Package,
    /// `package://` prefix dropped, the rest found beside the URDF or in an ancestor.
    StrippedPackage,
    /// A relative path, beside the URDF.
    Relative,
    /// An absolute path or `file://` URI.
    Absolute,
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Rule::Package => "package search path",
            Rule::StrippedPackage => "package prefix dropped (PyBullet-style fallback)",
            Rule::Relative => "relative to the URDF",
            Rule::Absolute => "absolute path",
        })
    }
}

/// A found mesh: where, by which rule, and whether letter case had to be ignored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resolved {
    pub path: PathBuf,
    pub rule: Rule,
    pub case_insensitive: bool,
}

/// Where to look for packages.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SearchPath {
    pub roots: Vec<PathBuf>,
}

impl SearchPath {
    /// `TANDEM_PACKAGE_PATH`, then `ROS_PACKAGE_PATH` (each a `:`-separated list).
    pub fn from_env() -> SearchPath {
        let mut roots = Vec::new();
        for var in ["TANDEM_PACKAGE_PATH", "ROS_PACKAGE_PATH"] {
            if let Some(list) = std::env::var_os(var) {
                roots.extend(std::env::split_paths(&list).filter(|p| !p.as_os_str().is_empty()));
            }
        }
        SearchPath { roots }
    }
}

/// Finds the file of `uri`, named in the URDF at `urdf`. `None` when no rule finds it.
pub fn resolve(uri: &str, urdf: &Path, search: &SearchPath) -> Option<Resolved> {
    let urdf_dir = urdf.parent().unwrap_or(Path::new("."));
    let ancestors: Vec<&Path> = urdf_dir.ancestors().collect();
    if let Some(rest) = uri.strip_prefix("package://") {
        let (name, inner) = rest.split_once('/').unwrap_or((rest, ""));
        // The package search path: the URDF's ancestors, then the configured roots.
        let roots = ancestors
            .iter()
            .map(|p| p.to_path_buf())
            .chain(search.roots.iter().cloned());
        for root in roots {
            for package in package_dirs(&root, name) {
                if let Some(r) = existing(&package.join(inner), Rule::Package) {
                    return Some(r);
                }
            }
        }
        // Fallbacks: the rest, or NAME/rest, beside the URDF or in an ancestor.
        for dir in &ancestors {
            for candidate in [dir.join(inner), dir.join(name).join(inner)] {
                if let Some(r) = existing(&candidate, Rule::StrippedPackage) {
                    return Some(r);
                }
            }
        }
        return None;
    }
    if let Some(path) = uri.strip_prefix("file://") {
        return existing(Path::new(path), Rule::Absolute);
    }
    let path = Path::new(uri);
    if path.is_absolute() {
        existing(path, Rule::Absolute)
    } else {
        existing(&urdf_dir.join(path), Rule::Relative)
    }
}

/// The folders under `root` (or `root` itself) that are package `name`.
fn package_dirs(root: &Path, name: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let is_package = |dir: &Path| {
        dir.file_name().is_some_and(|n| n == name)
            || std::fs::read_to_string(dir.join("package.xml"))
                .is_ok_and(|xml| xml.contains(&format!("<name>{name}</name>")))
    };
    if is_package(root) {
        found.push(root.to_path_buf());
    }
    let child = root.join(name);
    if child.is_dir() {
        found.push(child);
    }
    found
}

/// `path` if it is a file, else a file in its folder whose name matches ignoring case.
fn existing(path: &Path, rule: Rule) -> Option<Resolved> {
    if path.is_file() {
        return Some(Resolved {
            path: path.to_path_buf(),
            rule,
            case_insensitive: false,
        });
    }
    let (dir, name) = (path.parent()?, path.file_name()?.to_str()?);
    let entries = std::fs::read_dir(dir).ok()?;
    let mut matches: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.eq_ignore_ascii_case(name))
        })
        .collect();
    matches.sort();
    matches.into_iter().next().map(|path| Resolved {
        path,
        rule,
        case_insensitive: true,
    })
}
