//! Where a URDF mesh `filename` points to: a plain path, a `file://` URL or a `package://` URL.
//!
//! - A plain path is relative to the folder of the URDF file (absolute paths are kept).
//! - `file:///abs/path` (or `file://localhost/abs/path`, RFC 8089 §2) is an absolute path;
//!   `file://rel/path` is taken relative to the URDF's folder. `%XX` escapes are decoded.
//! - `package://NAME/rest` is `DIR/rest` for the first folder `DIR` named `NAME` found by
//!   1. walking up from the URDF's folder: the folder itself or an ancestor named `NAME`, or a
//!      child `NAME` of one of them (so `pkg/urdf/robot.urdf` finds `pkg/meshes/...` as
//!      `package://pkg/meshes/...`);
//!   2. then each folder of the [`PACKAGE_PATH_ENV`] variable (`:`-separated, as ROS 1): the
//!      folder itself if named `NAME`, or its child `NAME`.

use std::path::{Path, PathBuf};

use super::MeshError;

/// Environment variable searched for `package://` folders after the URDF's parents.
pub const PACKAGE_PATH_ENV: &str = "ROS_PACKAGE_PATH";

/// The file a URDF mesh `filename` refers to, for a URDF at `urdf_file`. The file's existence is
/// not checked, except while searching for a `package://` folder.
pub fn resolve_mesh_path(filename: &str, urdf_file: &Path) -> Result<PathBuf, MeshError> {
    let urdf_dir = urdf_file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."));
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
        let inner = percent_decode(inner);
        let env = std::env::var_os(PACKAGE_PATH_ENV);
        let env_dirs: Vec<PathBuf> = env
            .as_ref()
            .map(|v| std::env::split_paths(v).collect())
            .unwrap_or_default();
        return find_package(package, urdf_dir, &env_dirs)
            .map(|dir| dir.join(inner))
            .ok_or_else(|| MeshError::PackageNotFound {
                package: package.to_string(),
            });
    }
    if let Some(rest) = filename.strip_prefix("file://") {
        let rest = rest
            .strip_prefix("localhost/")
            .map_or(rest, |abs| &rest[rest.len() - abs.len() - 1..]);
        let path = PathBuf::from(percent_decode(rest));
        return Ok(if path.is_absolute() {
            path
        } else {
            urdf_dir.join(path)
        });
    }
    if has_url_scheme(filename) {
        return Err(MeshError::UnsupportedScheme {
            filename: filename.to_string(),
        });
    }
    let path = PathBuf::from(filename);
    Ok(if path.is_absolute() {
        path
    } else {
        urdf_dir.join(path)
    })
}

/// The folder of package `name`, searched as in the module doc.
fn find_package(name: &str, urdf_dir: &Path, env_dirs: &[PathBuf]) -> Option<PathBuf> {
    if name.is_empty() || name == "." || name == ".." {
        return None;
    }
    let start = urdf_dir
        .canonicalize()
        .unwrap_or_else(|_| urdf_dir.to_path_buf());
    let candidates = |dir: &Path| {
        let named =
            (dir.file_name().and_then(|n| n.to_str()) == Some(name)).then(|| dir.to_path_buf());
        let child = Some(dir.join(name)).filter(|c| c.is_dir());
        named.or(child)
    };
    start
        .ancestors()
        .find_map(candidates)
        .or_else(|| env_dirs.iter().find_map(|d| candidates(d)))
}

/// `scheme://` with a scheme of letters, digits, `+`, `-`, `.` (RFC 3986 §3.1), at least 2 long
/// so that a Windows drive letter (`C:`) is not taken for one.
fn has_url_scheme(s: &str) -> bool {
    match s.split_once("://") {
        Some((scheme, _)) => {
            scheme.len() >= 2
                && scheme.starts_with(|c: char| c.is_ascii_alphabetic())
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
        }
        None => false,
    }
}

/// Decodes `%XX` escapes (RFC 3986 §2.1); a malformed escape is kept as written.
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_and_file_paths() {
        let urdf = Path::new("/robots/r/urdf/r.urdf");
        assert_eq!(
            resolve_mesh_path("meshes/a.stl", urdf).expect("plain"),
            PathBuf::from("/robots/r/urdf/meshes/a.stl")
        );
        assert_eq!(
            resolve_mesh_path("/abs/a.stl", urdf).expect("absolute"),
            PathBuf::from("/abs/a.stl")
        );
        assert_eq!(
            resolve_mesh_path("file:///abs/my%20mesh.stl", urdf).expect("url"),
            PathBuf::from("/abs/my mesh.stl")
        );
        assert_eq!(
            resolve_mesh_path("file://localhost/abs/a.stl", urdf).expect("localhost"),
            PathBuf::from("/abs/a.stl")
        );
        assert_eq!(
            resolve_mesh_path("file://rel.obj", Path::new("r.urdf")).expect("relative url"),
            PathBuf::from("./rel.obj")
        );
        assert!(matches!(
            resolve_mesh_path("http://example.invalid/a.stl", urdf),
            Err(MeshError::UnsupportedScheme { .. })
        ));
    }

    #[test]
    fn package_urls_search_the_urdf_parents() {
        let root = std::env::temp_dir().join(format!("mesh_resolve_{}", std::process::id()));
        let urdf_dir = root.join("my_robot").join("urdf");
        std::fs::create_dir_all(&urdf_dir).expect("temp dir");
        std::fs::create_dir_all(root.join("other_pkg")).expect("temp dir");
        let urdf = urdf_dir.join("r.urdf");
        let found = resolve_mesh_path("package://my_robot/meshes/a.stl", &urdf).expect("ancestor");
        assert!(
            found.ends_with("my_robot/meshes/a.stl"),
            "{}",
            found.display()
        );
        let found = resolve_mesh_path("package://other_pkg/a.obj", &urdf).expect("sibling");
        assert!(found.ends_with("other_pkg/a.obj"), "{}", found.display());
        assert_eq!(
            find_package(
                "elsewhere",
                &urdf_dir,
                &[root.join("none"), root.join("other_pkg")]
            ),
            None
        );
        let env_pkg = root.join("env").join("elsewhere");
        std::fs::create_dir_all(&env_pkg).expect("temp dir");
        assert_eq!(
            find_package("elsewhere", &urdf_dir, &[root.join("env")]),
            Some(env_pkg)
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
