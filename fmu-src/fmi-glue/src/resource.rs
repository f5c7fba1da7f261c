//! `fmuResourceLocation`: a `file:` URI (RFC 8089) of the FMU's `resources` folder.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::PathBuf;

/// Turns a `file:` URI into a path. Accepted forms: `file:///abs/path`, `file:/abs/path` and
/// `file://localhost/abs/path`, with percent-encoding (`%20` for a space). Other hosts, other
/// schemes and malformed escapes are errors.
pub fn uri_to_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file:")
        .ok_or_else(|| format!("resource location '{uri}' is not a file: URI"))?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // authority: empty or "localhost"
        let slash = after.find('/').ok_or_else(|| format!("resource location '{uri}' has no path"))?;
        let host = &after[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!("resource location '{uri}' names the host '{host}': only local files are supported"));
        }
        &after[slash..]
    } else if rest.starts_with('/') {
        rest
    } else {
        return Err(format!("resource location '{uri}' is not an absolute file: URI"));
    };
    let bytes = percent_decode(path).ok_or_else(|| format!("resource location '{uri}' has a malformed %-escape"))?;
    Ok(PathBuf::from(OsString::from_vec(bytes)))
}

/// The file `relative` inside the FMU's `resources` folder, if it stays there: no `..` (nor a
/// root), and, if the file exists, no symbolic link leading out of the folder (both resolved).
/// The error says how it leaves: "('..')" or "(through a symbolic link)".
pub fn inside_resources(resources: &std::path::Path, relative: &str) -> Result<PathBuf, String> {
    use std::path::Component;
    let rel = std::path::Path::new(relative);
    if rel.components().any(|c| !matches!(c, Component::Normal(_) | Component::CurDir)) {
        return Err("('..')".into());
    }
    let path = resources.join(rel);
    if let (Ok(real), Ok(root)) = (path.canonicalize(), resources.canonicalize())
        && !real.starts_with(&root)
    {
        return Err("(through a symbolic link)".into());
    }
    Ok(path)
}

fn percent_decode(s: &str) -> Option<Vec<u8>> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            let hex = std::str::from_utf8(hex).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A relative resource stays inside: `..` is refused (whether or not it would come back), a
    /// link out of the folder is refused, a file or a link inside is the joined path.
    #[test]
    fn a_relative_resource_stays_inside_the_resources_folder() {
        let dir = std::env::temp_dir().join(format!("fmi-glue-resources-{}", std::process::id()));
        let res = dir.join("resources");
        std::fs::create_dir_all(res.join("sub")).unwrap();
        std::fs::write(res.join("t.csv"), "x").unwrap();
        std::os::unix::fs::symlink("/etc/passwd", res.join("out.csv")).unwrap();
        std::os::unix::fs::symlink("t.csv", res.join("in.csv")).unwrap();
        let r = |p: &str| inside_resources(&res, p);
        let got = (r("t.csv"), r("./sub/../t.csv"), r("../../../../etc/passwd"), r("out.csv"), r("in.csv"), r("missing.csv"));
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(got.0, Ok(res.join("t.csv")));
        assert_eq!(got.1, Err("('..')".into()));
        assert_eq!(got.2, Err("('..')".into()));
        assert_eq!(got.3, Err("(through a symbolic link)".into()));
        assert_eq!(got.4, Ok(res.join("in.csv")));
        assert_eq!(got.5, Ok(res.join("missing.csv")));
    }

    #[test]
    fn accepted_forms() {
        assert_eq!(uri_to_path("file:///tmp/a b/res").unwrap(), PathBuf::from("/tmp/a b/res"));
        assert_eq!(uri_to_path("file:///tmp/a%20b/resources/").unwrap(), PathBuf::from("/tmp/a b/resources/"));
        assert_eq!(uri_to_path("file:/tmp/x%2Fy").unwrap(), PathBuf::from("/tmp/x/y"));
        assert_eq!(uri_to_path("file://localhost/tmp/r").unwrap(), PathBuf::from("/tmp/r"));
        assert_eq!(uri_to_path("file:///tmp/%C3%A9t%C3%A9").unwrap(), PathBuf::from("/tmp/été"));
    }

    #[test]
    fn rejected_forms() {
        for bad in ["/tmp/x", "http://h/x", "file://server/share", "file:rel/x", "file:///a%2", "file:///a%zz"] {
            assert!(uri_to_path(bad).is_err(), "{bad}");
        }
    }
}
