//! All-or-nothing output files: every output of a command is checked before any work starts,
//! written to a temporary file in its target directory, and renamed into place only once every
//! output of the command was written. On any error (or a panic) the temporaries are removed, the
//! directories the set created are removed again if they stayed empty, and no destination is
//! touched.
//!
//! Rules (docs/robustness.md):
//! - an output may not be one of the command's inputs (same device and inode), nor two outputs
//!   the same path;
//! - an existing destination must be a regular file: a directory, a symbolic link, a FIFO, a
//!   device or a socket is refused (the rename would replace the link or the node itself, not
//!   write through it);
//! - a file output's directory must exist ([`Outputs::plan`]); an output inside a directory the
//!   command makes (`--out DIR` of `study` and `field`) may have missing directories, created
//!   when the outputs are written ([`Outputs::plan_in_dir`]), as long as the nearest existing
//!   ancestor is a directory;
//! - files are created with mode `0666` less the process's umask, like any other tool's output.
//!
//! The renames at [`Outputs::commit`] happen one after the other; each is atomic, the set is
//! not (a rename can only fail there if the directory vanished or the disk went read-only
//! between the write and the rename).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// Identity of a file: device and inode on Unix, the canonical path elsewhere.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FileId(#[cfg(unix)] (u64, u64), #[cfg(not(unix))] PathBuf);

impl FileId {
    fn of(path: &Path) -> Option<Self> {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let m = std::fs::metadata(path).ok()?;
            Some(Self((m.dev(), m.ino())))
        }
        #[cfg(not(unix))]
        {
            std::fs::canonicalize(path).ok().map(Self)
        }
    }
}

/// A set of output files written together (see the module docs).
#[derive(Debug, Default)]
pub struct Outputs {
    inputs: Vec<(PathBuf, FileId)>,
    /// Planned destinations, and whether their missing directories may be created.
    planned: Vec<(PathBuf, bool)>,
    staged: Vec<(tempfile::NamedTempFile, PathBuf)>,
    created_dirs: Vec<PathBuf>,
}

impl Outputs {
    /// An empty set that protects `inputs` (files that do not exist are ignored).
    pub fn new<'a>(inputs: impl IntoIterator<Item = &'a Path>) -> Self {
        let mut o = Self::default();
        for p in inputs {
            o.protect(p);
        }
        o
    }

    /// Records one more input file that no output may replace.
    pub fn protect(&mut self, input: &Path) {
        if let Some(id) = FileId::of(input) {
            self.inputs.push((input.to_owned(), id));
        }
    }

    /// Checks an output file before any work is done; its directory must exist. `what` names it
    /// in errors (e.g. `--out`).
    pub fn plan(&mut self, path: &Path, what: &str) -> Result<()> {
        self.plan_with(path, what, false)
    }

    /// Checks an output inside a directory the command makes: missing directories on its way
    /// are created when it is written.
    pub fn plan_in_dir(&mut self, path: &Path, what: &str) -> Result<()> {
        self.plan_with(path, what, true)
    }

    fn plan_with(&mut self, path: &Path, what: &str, create: bool) -> Result<()> {
        check_destination(path, what)?;
        if !create
            && let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
            && !dir.is_dir()
        {
            bail!("{what} {}: the directory {} does not exist", path.display(), dir.display());
        }
        if let Some(id) = FileId::of(path)
            && let Some((input, _)) = self.inputs.iter().find(|(_, i)| *i == id)
        {
            bail!(
                "{what} {} is the input file {}: an output never replaces an input; choose another name",
                path.display(),
                input.display()
            );
        }
        if self.planned.iter().any(|(p, _)| p == path) {
            bail!("{what} {} is given for two outputs", path.display());
        }
        self.planned.push((path.to_owned(), create));
        Ok(())
    }

    /// Writes one output into its temporary file (the destination is planned if it was not).
    pub fn write(&mut self, path: &Path, write: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
        if !self.planned.iter().any(|(p, _)| p == path) {
            self.plan(path, "output")?;
        }
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        };
        self.create_dir(&dir)?;
        let mut tmp = temp_builder()
            .tempfile_in(&dir)
            .with_context(|| format!("cannot create a file in {}", display_dir(&dir)))?;
        {
            let mut buf = std::io::BufWriter::new(tmp.as_file_mut());
            write(&mut buf).with_context(|| format!("cannot write {}", path.display()))?;
            buf.flush().with_context(|| format!("cannot write {}", path.display()))?;
        }
        tmp.as_file().sync_data().with_context(|| format!("cannot write {} to disk", path.display()))?;
        self.staged.push((tmp, path.to_owned()));
        Ok(())
    }

    /// Writes bytes as one output.
    pub fn write_bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        self.write(path, |w| Ok(w.write_all(bytes)?))
    }

    /// Renames every written output into place.
    pub fn commit(mut self) -> Result<()> {
        for (tmp, dest) in std::mem::take(&mut self.staged) {
            tmp.persist(&dest).map_err(|e| e.error).with_context(|| format!("cannot write {}", dest.display()))?;
        }
        self.created_dirs.clear();
        Ok(())
    }

    fn create_dir(&mut self, dir: &Path) -> Result<()> {
        if dir.is_dir() {
            return Ok(());
        }
        let mut missing = Vec::new();
        let mut d = dir;
        while !d.as_os_str().is_empty() && !d.exists() {
            missing.push(d.to_owned());
            d = d.parent().unwrap_or(Path::new(""));
        }
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create the directory {}", dir.display()))?;
        // Innermost last, so that dropping removes them innermost first.
        self.created_dirs.extend(missing.into_iter().rev());
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        // Temporaries delete themselves; then the directories this set created, if empty.
        self.staged.clear();
        for d in self.created_dirs.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

fn display_dir(dir: &Path) -> String {
    if dir == Path::new(".") { "the current directory".to_owned() } else { dir.display().to_string() }
}

fn temp_builder() -> tempfile::Builder<'static, 'static> {
    let mut b = tempfile::Builder::new();
    b.prefix(".terrawatt-").suffix(".part");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // The mode is passed to open(2), so the umask applies as for any other tool's output.
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b
}

/// Checks that `path` can be an output file: an existing destination is a regular file, and
/// the nearest existing ancestor is a directory.
pub fn check_destination(path: &Path, what: &str) -> Result<()> {
    if path.as_os_str().is_empty() {
        bail!("{what}: the path is empty");
    }
    match std::fs::symlink_metadata(path) {
        Ok(m) => {
            let kind = m.file_type();
            if kind.is_symlink() {
                bail!(
                    "{what} {} is a symbolic link; outputs are replaced atomically, which would replace the link, not its target: give the target's path",
                    path.display()
                );
            }
            if kind.is_dir() {
                bail!("{what} {} is a directory; give a file name", path.display());
            }
            if !kind.is_file() {
                bail!(
                    "{what} {} is not a regular file (a device, FIFO or socket); terrawatt writes regular files only — omit the option to get nothing, or write to a file and copy it",
                    path.display()
                );
            }
        }
        // A missing file, or a file on the way (`file.csv/x.csv`): the walk below names it.
        Err(e) if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory) => {}
        Err(e) => bail!("{what} {}: {}", path.display(), io_message(&e)),
    }
    let mut ancestor = path.parent();
    while let Some(a) = ancestor {
        if a.as_os_str().is_empty() {
            break;
        }
        match std::fs::metadata(a) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) => bail!("{what} {}: {} is not a directory", path.display(), a.display()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => ancestor = a.parent(),
            Err(e) => bail!("{what} {}: {}: {}", path.display(), a.display(), io_message(&e)),
        }
    }
    Ok(())
}

/// An I/O error's message without the `(os error N)` suffix.
pub fn io_message(e: &std::io::Error) -> String {
    let s = e.to_string();
    match s.find(" (os error") {
        Some(i) => s[..i].to_owned(),
        None => s,
    }
}

/// `text` cut to at most `max` characters (with `…` where it was cut), for quoting user input
/// in error messages.
pub fn cut(text: &str, max: usize) -> String {
    if text.chars().count() <= max {
        text.to_owned()
    } else {
        let mut s: String = text.chars().take(max).collect();
        s.push('…');
        s
    }
}

/// `text` on one line: line breaks, tabs and other control characters (which a file name or a
/// quoted value from a file may hold) escaped as `\n`, `\t`, `\u{…}`.
pub fn one_line(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Writes one file atomically (a set of one output).
pub fn write_atomically(path: &Path, write: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let mut o = Outputs::default();
    o.write(path, write)?;
    o.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_made_one_line() {
        assert_eq!(one_line("cannot read /tmp/a\nb.csv:\tx"), "cannot read /tmp/a\\nb.csv:\\tx");
        assert_eq!(one_line("plain é"), "plain é");
    }

    #[test]
    fn nothing_lands_unless_committed() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.txt");
        let b = dir.path().join("sub/deeper/b.txt");
        {
            let mut o = Outputs::default();
            o.plan_in_dir(&b, "--out").unwrap();
            o.write_bytes(&a, b"a").unwrap();
            o.write_bytes(&b, b"b").unwrap();
            // dropped without commit
        }
        assert!(!a.exists() && !b.exists());
        assert!(!dir.path().join("sub").exists(), "created directories are removed again");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no temporaries left");
        let mut o = Outputs::default();
        assert!(o.plan(&b, "--out").unwrap_err().to_string().contains("does not exist"));
        o.plan_in_dir(&b, "--out").unwrap();
        o.write_bytes(&a, b"a").unwrap();
        o.write_bytes(&b, b"b").unwrap();
        o.commit().unwrap();
        assert_eq!(std::fs::read(&b).unwrap(), b"b");
    }

    #[test]
    fn refuses_inputs_links_nodes_and_directories() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.csv");
        std::fs::write(&input, "1\n").unwrap();
        let mut o = Outputs::new([input.as_path()]);
        let e = o.plan(&input, "--out").unwrap_err().to_string();
        assert!(e.contains("is the input file"), "{e}");
        // The same file through another name.
        let alias = dir.path().join(".").join("in.csv");
        assert!(o.plan(&alias, "--out").is_err());
        #[cfg(unix)]
        {
            let link = dir.path().join("link.csv");
            std::os::unix::fs::symlink(&input, &link).unwrap();
            let e = o.plan(&link, "--out").unwrap_err().to_string();
            assert!(e.contains("symbolic link"), "{e}");
            let e = o.plan(Path::new("/dev/null"), "--out").unwrap_err().to_string();
            assert!(e.contains("not a regular file"), "{e}");
        }
        let e = o.plan(dir.path(), "--out").unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        let e = o.plan(&input.join("x.csv"), "--out").unwrap_err().to_string();
        assert!(e.contains("is not a directory"), "{e}");
        let p = dir.path().join("new.csv");
        o.plan(&p, "--out").unwrap();
        assert!(o.plan(&p, "--png").unwrap_err().to_string().contains("two outputs"));
        assert_eq!(std::fs::read(&input).unwrap(), b"1\n");
    }

    #[cfg(unix)]
    #[test]
    fn files_get_the_usual_mode() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.csv");
        write_atomically(&p, |w| Ok(w.write_all(b"x")?)).unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        // A file created the ordinary way (0666 less the umask) has the same mode.
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let expected = std::fs::metadata(&plain).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, expected, "{mode:o} vs {expected:o}");
    }
}
