//! Writes a command's output files all or nothing: each goes to a temporary file in
//! its own folder and is renamed into place only once every file is written, so an
//! error leaves neither a half-written file nor a fresh file beside a stale one, and
//! never writes over one of the command's inputs. A path that names something other
//! than a file (`/dev/stdout`, a pipe) is written to directly, once every file is
//! staged: renaming over it would replace the device with a file (as root, even
//! `/dev/null`). A symbolic link is followed, so the file it names is replaced and the
//! link kept.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes every `(path, contents)`, or none of them; the error names the file and
/// what went wrong. Folders are created as needed.
pub(crate) fn write_all(files: &[(PathBuf, Vec<u8>)], inputs: &[&Path]) -> Result<(), String> {
    for (path, _) in files {
        if let Some(input) = inputs.iter().find(|input| same_file(input, path)) {
            return Err(format!(
                "{} is an input of this command ({}); specc does not write over its input",
                path.display(),
                input.display()
            ));
        }
    }
    // What would make a rename fail once the others are done, found before any write.
    if let Some((path, _)) = files.iter().find(|(path, _)| path.is_dir()) {
        return Err(format!("cannot write {}: it is a folder", path.display()));
    }
    let cannot = |path: &Path, e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let (streams, files): (Vec<_>, Vec<_>) = files.iter().partition(|(path, _)| is_stream(path));
    let mut staged: Vec<(PathBuf, PathBuf, &Path)> = Vec::new();
    let result = files.iter().try_for_each(|(path, contents)| {
        let target = through_links(path);
        let temporary = stage(&target, contents).map_err(|e| cannot(path, e))?;
        staged.push((temporary, target, path));
        Ok(())
    });
    let result = result.and_then(|()| {
        streams.iter().try_for_each(|(path, contents)| {
            std::fs::OpenOptions::new()
                .append(true)
                .open(path)
                .and_then(|mut f| f.write_all(contents))
                .map_err(|e| cannot(path, e))
        })
    });
    let result = result.and_then(|()| {
        staged
            .iter()
            .try_for_each(|(temporary, target, path)| std::fs::rename(temporary, target).map_err(|e| cannot(path, e)))
    });
    if result.is_err() {
        for (temporary, _, _) in &staged {
            let _ = std::fs::remove_file(temporary);
        }
    }
    result
}

/// Writes `contents` to a new temporary file beside `path` and returns its name.
fn stage(path: &Path, contents: &[u8]) -> std::io::Result<PathBuf> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&folder)?;
    let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    // The process id keeps two runs writing the same output from sharing a temporary.
    let temporary = folder.join(format!(".{name}.{}.tmp", std::process::id()));
    let written = std::fs::File::create(&temporary).and_then(|mut f| f.write_all(contents).and_then(|()| f.sync_all()));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&temporary);
        return Err(e);
    }
    Ok(temporary)
}

/// Whether `path` is written in place: it exists and is not a regular file or folder
/// once links are followed (a device, a pipe, a socket), or it is one of the system's
/// names for an open file (`/dev/stdout` is a link to `/proc/self/fd/1`, which names
/// whatever the shell opened, perhaps with `>>`).
fn is_stream(path: &Path) -> bool {
    let system = |p: &Path| p.starts_with("/dev") || p.starts_with("/proc");
    system(path)
        || std::fs::read_link(path).is_ok_and(|link| system(&link))
        || std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// The file a link names, so that the rename replaces the file and keeps the link
/// (a dangling link: the name it points to); any other path as it is.
fn through_links(path: &Path) -> PathBuf {
    match std::fs::read_link(path) {
        Ok(link) => path.canonicalize().unwrap_or_else(|_| path.with_file_name(link)),
        Err(_) => path.to_path_buf(),
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("specc-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("the temporary folder is writable");
        dir
    }

    #[test]
    fn every_file_is_written_and_no_temporary_is_left() {
        let dir = scratch("all");
        let files = vec![(dir.join("a.csv"), b"a".to_vec()), (dir.join("sub/b.svg"), b"b".to_vec())];
        write_all(&files, &[]).expect("a writable folder");
        assert_eq!(std::fs::read(dir.join("a.csv")).unwrap(), b"a");
        assert_eq!(std::fs::read(dir.join("sub/b.svg")).unwrap(), b"b");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn a_failure_leaves_nothing_new_and_names_the_file() {
        let dir = scratch("none");
        // The second output's folder is a file, so the second write fails.
        std::fs::write(dir.join("blocker"), "x").unwrap();
        let files = vec![(dir.join("a.csv"), b"a".to_vec()), (dir.join("blocker/b.svg"), b"b".to_vec())];
        let e = write_all(&files, &[]).expect_err("a folder that is a file");
        assert!(e.contains("blocker/b.svg"), "{e}");
        let names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names, ["blocker"], "the first file is neither written nor left as a temporary");
    }

    #[cfg(unix)]
    #[test]
    fn a_device_is_written_in_place_and_a_link_is_kept() {
        let dir = scratch("device");
        let null = Path::new("/dev/null");
        let before = std::fs::symlink_metadata(null).expect("/dev/null exists").file_type();
        write_all(&[(null.to_path_buf(), b"x".to_vec()), (dir.join("a.csv"), b"a".to_vec())], &[])
            .expect("/dev/null is writable");
        assert_eq!(std::fs::symlink_metadata(null).unwrap().file_type(), before, "/dev/null is still a device");
        std::fs::write(dir.join("real.csv"), "old").unwrap();
        std::os::unix::fs::symlink("real.csv", dir.join("link.csv")).unwrap();
        write_all(&[(dir.join("link.csv"), b"new".to_vec())], &[]).expect("a link to a writable file");
        assert!(std::fs::symlink_metadata(dir.join("link.csv")).unwrap().file_type().is_symlink(), "the link is kept");
        assert_eq!(std::fs::read_to_string(dir.join("real.csv")).unwrap(), "new");
    }

    #[test]
    fn an_input_is_never_written_over() {
        let dir = scratch("input");
        let input = dir.join("in.spec");
        std::fs::write(&input, "state x").unwrap();
        let e = write_all(&[(dir.join("./in.spec"), b"y".to_vec())], &[&input]).expect_err("the input");
        assert!(e.contains("does not write over its input"), "{e}");
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "state x");
    }
}
