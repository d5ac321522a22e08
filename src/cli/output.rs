//! Writes a command's output files all or nothing: each goes to a temporary file in
//! its own folder and is renamed into place only once every file is written, so an
//! error leaves neither a half-written file nor a fresh file beside a stale one, and
//! never writes over one of the command's inputs.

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
    let mut staged: Vec<(PathBuf, &Path)> = Vec::new();
    let result = files.iter().try_for_each(|(path, contents)| {
        let temporary = stage(path, contents).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        staged.push((temporary, path));
        Ok(())
    });
    let result = result.and_then(|()| {
        staged.iter().try_for_each(|(temporary, path)| {
            std::fs::rename(temporary, path).map_err(|e| format!("cannot write {}: {e}", path.display()))
        })
    });
    if result.is_err() {
        for (temporary, _) in &staged {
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
