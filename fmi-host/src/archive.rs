//! The FMU archive: a zip with `modelDescription.xml`, `binaries/<platform>/<id>.so`,
//! `resources/` and `documentation/`. Writing (deflate, atomic) and extraction to a temporary
//! directory that is removed when dropped.

use anyhow::{anyhow, bail, Context, Result};
use stage_files::{sibling_temporary, unique_counter};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The entry every FMU must have.
pub const MODEL_DESCRIPTION: &str = "modelDescription.xml";
/// The platform folder of the binary this tool builds and loads.
pub const PLATFORM: &str = "linux64";
/// Where the design point rides along.
pub const DESIGN_ENTRY: &str = "resources/design.json";

/// `binaries/linux64/<model_identifier>.so`.
pub fn binary_entry(model_identifier: &str) -> String {
    format!("binaries/{PLATFORM}/{model_identifier}.so")
}

/// Writes a zip of `entries` (name, bytes), every entry deflated, to `path` atomically: the zip is
/// written next to `path` under a temporary name and renamed into place once complete.
pub fn write_zip_atomically(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<()> {
    let temporary = sibling_temporary(path);
    let result = write_zip(&temporary, entries).and_then(|()| {
        std::fs::rename(&temporary, path)
            .with_context(|| format!("renaming {} to {}", temporary.display(), path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .with_context(|| format!("adding {name} to {}", path.display()))?;
        zip.write_all(bytes)?;
    }
    let mut writer = zip.finish()?;
    writer.flush()?;
    writer
        .into_inner()
        .map_err(|e| anyhow!("flushing {}: {}", path.display(), e.error()))?
        .sync_all()?;
    Ok(())
}

/// An opened FMU archive (entry names and contents on demand).
pub struct Archive {
    zip: zip::ZipArchive<std::fs::File>,
    path: PathBuf,
}

impl Archive {
    /// Opens `path` as a zip; a file that is not one gives an error naming it.
    pub fn open(path: &Path) -> Result<Self> {
        let file =
            std::fs::File::open(path).with_context(|| format!("opening FMU {}", path.display()))?;
        let zip = zip::ZipArchive::new(file).with_context(|| {
            format!(
                "{} is not an FMU: not a readable zip archive",
                path.display()
            )
        })?;
        Ok(Archive {
            zip,
            path: path.to_path_buf(),
        })
    }

    pub fn entry_names(&self) -> Vec<String> {
        self.zip.file_names().map(str::to_owned).collect()
    }

    pub fn contains(&self, name: &str) -> bool {
        self.zip.index_for_name(name).is_some()
    }

    /// The bytes of entry `name`; a missing entry is an error naming it.
    pub fn read(&mut self, name: &str) -> Result<Vec<u8>> {
        read_entry(&mut self.zip, name, &self.path)
    }

    /// `read` as UTF-8 text.
    pub fn read_text(&mut self, name: &str) -> Result<String> {
        String::from_utf8(self.read(name)?)
            .map_err(|_| anyhow!("{name} in {} is not UTF-8 text", self.path.display()))
    }

    /// Extracts every entry below `dir` (entries escaping the directory are refused by `zip`).
    pub fn extract(&mut self, dir: &Path) -> Result<()> {
        self.zip
            .extract(dir)
            .with_context(|| format!("extracting {} to {}", self.path.display(), dir.display()))
    }
}

fn read_entry<R: Read + Seek>(
    zip: &mut zip::ZipArchive<R>,
    name: &str,
    path: &Path,
) -> Result<Vec<u8>> {
    let mut entry = match zip.by_name(name) {
        Ok(entry) => entry,
        Err(zip::result::ZipError::FileNotFound) => {
            bail!("{} has no {name}", path.display())
        }
        Err(e) => return Err(e).with_context(|| format!("reading {name} from {}", path.display())),
    };
    let mut bytes = Vec::with_capacity(entry.size() as usize);
    entry
        .read_to_end(&mut bytes)
        .with_context(|| format!("reading {name} from {} (corrupt archive?)", path.display()))?;
    Ok(bytes)
}

/// A fresh directory under the system temporary directory, removed with its contents on drop.
#[derive(Debug)]
pub struct TempDir {
    path: PathBuf,
}

impl TempDir {
    pub fn new(prefix: &str) -> Result<Self> {
        let base = std::env::temp_dir();
        for _ in 0..100 {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.subsec_nanos());
            let path = base.join(format!(
                "{prefix}-{}-{}-{nanos}",
                std::process::id(),
                unique_counter()
            ));
            match std::fs::create_dir(&path) {
                Ok(()) => return Ok(TempDir { path }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e).with_context(|| format!("creating {}", path.display())),
            }
        }
        bail!(
            "cannot create a temporary directory under {}",
            base.display()
        )
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// `file:///...` URI of an absolute directory, percent-encoding every byte outside the RFC 3986
/// unreserved set and '/', with a trailing slash (FMI 2.0 section 2.1.5: the resources folder).
pub fn file_uri(dir: &Path) -> Result<String> {
    use std::os::unix::ffi::OsStrExt;
    let absolute =
        std::path::absolute(dir).with_context(|| format!("absolute path of {}", dir.display()))?;
    // Everything but the RFC 3986 unreserved characters and the path separator.
    const ESCAPED: &percent_encoding::AsciiSet = &percent_encoding::NON_ALPHANUMERIC
        .remove(b'-')
        .remove(b'.')
        .remove(b'_')
        .remove(b'~')
        .remove(b'/');
    let mut uri = String::from("file://");
    uri.extend(percent_encoding::percent_encode(
        absolute.as_os_str().as_bytes(),
        ESCAPED,
    ));
    if !uri.ends_with('/') {
        uri.push('/');
    }
    Ok(uri)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uri_percent_encodes_and_keeps_slashes() {
        let uri = file_uri(Path::new("/tmp/a b/r%s/ü")).unwrap();
        // RFC 3986: space -> %20, '%' -> %25, UTF-8 bytes of u-umlaut (C3 BC) -> %C3%BC.
        assert_eq!(uri, "file:///tmp/a%20b/r%25s/%C3%BC/");
    }

    #[test]
    fn zip_round_trip_and_missing_entry_error() {
        let dir = TempDir::new("archive-test").unwrap();
        let path = dir.path().join("x.fmu");
        let entries = vec![("a/b.txt".to_string(), b"hello".to_vec())];
        write_zip_atomically(&path, &entries).unwrap();
        let mut archive = Archive::open(&path).unwrap();
        assert_eq!(archive.read_text("a/b.txt").unwrap(), "hello");
        let err = archive.read(MODEL_DESCRIPTION).unwrap_err().to_string();
        assert!(err.contains("has no modelDescription.xml"), "{err}");
        // Only the final file remains: the temporary was renamed.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_file_that_is_not_a_zip_is_refused_by_name() {
        let dir = TempDir::new("archive-test").unwrap();
        let path = dir.path().join("bad.fmu");
        std::fs::write(&path, b"not a zip").unwrap();
        let err = format!("{:#}", Archive::open(&path).err().unwrap());
        assert!(err.contains("is not an FMU"), "{err}");
    }
}
