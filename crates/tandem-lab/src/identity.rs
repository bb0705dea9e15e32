//! The identity of a scene: a digest of its bytes and of the human-model data it names.

use std::path::Path;

use crate::LabError;

/// FNV-1a, 64 bits, as 16 hex digits: a digest to tell files apart (not a secure hash).
pub fn fnv64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The identity of a scene file and of the human-model data it names (which decide episodes
/// too): a digest of their bytes.
pub fn scene_digest(scene: &Path) -> Result<String, LabError> {
    let read = |p: &Path| std::fs::read(p).map_err(|e| LabError::file(p, e));
    let mut bytes = read(scene)?;
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let parsed: toml::Table =
        toml::from_str(&text).map_err(|e| LabError::file(scene, e.message()))?;
    if let Some(human) = parsed.get("human").and_then(|h| h.as_table()) {
        for key in ["demonstrations", "strokes"] {
            if let Some(name) = human.get(key).and_then(|v| v.as_str()) {
                bytes.extend(read(&scene.with_file_name(name))?);
            }
        }
    }
    Ok(fnv64(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv64_is_the_published_function() {
        assert_eq!(fnv64(b""), "cbf29ce484222325");
        assert_eq!(fnv64(b"a"), "af63dc4c8601ec8c");
    }
}
