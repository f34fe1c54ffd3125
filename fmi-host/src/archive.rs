//! The FMU archive: a zip with `modelDescription.xml`, `binaries/<platform>/<id>.so`,
//! `resources/` and `documentation/`. Writing (deflate, atomic) and extraction to a temporary
//! directory that is removed when dropped.

use crate::error::{bail, invalid, Context, Error, Result};
use stage_files::sibling_temporary;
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
        zip.write_all(bytes)
            .with_context(|| format!("writing {name} to {}", path.display()))?;
    }
    let writing = || format!("writing {}", path.display());
    let mut writer = zip.finish().with_context(writing)?;
    writer.flush().with_context(writing)?;
    writer
        .into_inner()
        .map_err(|e| Error::Io {
            context: format!("flushing {}", path.display()),
            source: e.into_error(),
        })?
        .sync_all()
        .with_context(writing)?;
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
        // An `.ssp` is a zip as well; the messages name what the user passed.
        let noun = match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("ssp") => "SSP",
            _ => "FMU",
        };
        if path.is_dir() {
            bail!(
                "{} is a directory, not an {noun} file (an {noun} is a zip archive)",
                path.display()
            );
        }
        let file = std::fs::File::open(path)
            .with_context(|| format!("opening {noun} {}", path.display()))?;
        let zip = zip::ZipArchive::new(file).with_context(|| {
            format!(
                "{} is not an {noun}: not a readable zip archive",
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
            .map_err(|_| invalid!("{name} in {} is not UTF-8 text", self.path.display()))
    }

    /// Extracts every entry below `dir`. Refused before anything is written: a symlink entry (its
    /// target would be followed out of the archive: a library or a design point loaded from
    /// elsewhere), an entry whose path is absolute or leaves `dir` (`..`, zip-slip), more than
    /// [`MAX_ENTRIES`] entries, or more than [`MAX_EXTRACTED_BYTES`] uncompressed in total.
    pub fn extract(&mut self, dir: &Path) -> Result<()> {
        let names = self.checked_entries()?;
        let root = dir
            .canonicalize()
            .with_context(|| format!("resolving {}", dir.display()))?;
        let mut written: u64 = 0;
        for (index, relative) in names.into_iter().enumerate() {
            let mut entry = self
                .zip
                .by_index(index)
                .with_context(|| format!("reading entry {index} of {}", self.path.display()))?;
            let target = root.join(&relative);
            if entry.is_dir() {
                std::fs::create_dir_all(&target)
                    .with_context(|| format!("creating {}", target.display()))?;
                continue;
            }
            let parent = target.parent().unwrap_or(&root);
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
            // Nothing extracted is a symlink, but check the resolved parent anyway.
            let resolved = parent
                .canonicalize()
                .with_context(|| format!("resolving {}", parent.display()))?;
            if !resolved.starts_with(&root) {
                bail!(
                    "{}: entry {} would be written outside the extraction folder",
                    self.path.display(),
                    relative.display()
                );
            }
            let mut file = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&target)
                .with_context(|| {
                    format!(
                        "{}: writing entry {} (duplicate entry?)",
                        self.path.display(),
                        relative.display()
                    )
                })?;
            let budget = MAX_EXTRACTED_BYTES - written;
            let copied = std::io::copy(&mut (&mut entry).take(budget + 1), &mut file)
                .with_context(|| {
                    format!(
                        "extracting {} from {} (corrupt archive?)",
                        relative.display(),
                        self.path.display()
                    )
                })?;
            if copied > budget {
                bail!(
                    "{} unpacks to more than {} bytes (limit MAX_EXTRACTED_BYTES)",
                    self.path.display(),
                    MAX_EXTRACTED_BYTES
                );
            }
            written += copied;
        }
        Ok(())
    }

    /// Every entry's relative path, in index order, after the checks `extract` documents.
    fn checked_entries(&mut self) -> Result<Vec<PathBuf>> {
        let count = self.zip.len();
        if count > MAX_ENTRIES {
            bail!(
                "{} has {count} entries (limit {MAX_ENTRIES})",
                self.path.display()
            );
        }
        let mut names = Vec::with_capacity(count);
        let mut declared: u64 = 0;
        for index in 0..count {
            let entry = self
                .zip
                .by_index_raw(index)
                .with_context(|| format!("reading entry {index} of {}", self.path.display()))?;
            let name = entry.name().to_owned();
            if entry.is_symlink() {
                bail!(
                    "{}: entry {name:?} is a symbolic link; an FMU must not contain links \
                     (they can point outside the archive)",
                    self.path.display()
                );
            }
            let relative = entry
                .enclosed_name()
                .filter(|p| {
                    p.components()
                        .all(|c| matches!(c, std::path::Component::Normal(_)))
                })
                .ok_or_else(|| {
                    invalid!(
                        "{}: entry {name:?} leaves the extraction folder (absolute path or '..')",
                        self.path.display()
                    )
                })?;
            declared = declared.saturating_add(entry.size());
            names.push(relative);
        }
        if declared > MAX_EXTRACTED_BYTES {
            bail!(
                "{} declares {declared} bytes uncompressed (limit {MAX_EXTRACTED_BYTES})",
                self.path.display()
            );
        }
        Ok(names)
    }
}

/// Largest entry read into memory (`Archive::read`: the model description, the design point), 256 MiB.
pub const MAX_ENTRY_READ_BYTES: u64 = 256 << 20;
/// Most entries an archive may have to be extracted.
pub const MAX_ENTRIES: usize = 10_000;
/// Most bytes an archive may unpack to (declared sizes and bytes actually written), 2 GiB.
pub const MAX_EXTRACTED_BYTES: u64 = 2 << 30;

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
    if entry.is_symlink() {
        bail!(
            "{name} in {} is a symbolic link; an FMU must not contain links (they can point outside the archive)",
            path.display()
        );
    }
    // The declared size is the archive's word, not a fact: cap the reservation and the read.
    let mut bytes = Vec::with_capacity(entry.size().min(1 << 20) as usize);
    (&mut entry)
        .take(MAX_ENTRY_READ_BYTES + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("reading {name} from {} (corrupt archive?)", path.display()))?;
    if bytes.len() as u64 > MAX_ENTRY_READ_BYTES {
        bail!(
            "{name} in {} is larger than {MAX_ENTRY_READ_BYTES} bytes (limit for an entry read into memory)",
            path.display()
        );
    }
    Ok(bytes)
}

/// A fresh directory under the system temporary directory (`tempfile`), removed with its
/// contents on drop, on every path out of the code that holds it.
#[derive(Debug)]
pub struct TempDir {
    dir: tempfile::TempDir,
}

impl TempDir {
    /// A new directory `<prefix>-<random>` under [`std::env::temp_dir`].
    pub fn new(prefix: &str) -> Result<Self> {
        let dir = tempfile::Builder::new()
            .prefix(&format!("{prefix}-"))
            .tempdir()
            .with_context(|| {
                format!(
                    "cannot create a temporary directory under {}",
                    std::env::temp_dir().display()
                )
            })?;
        Ok(TempDir { dir })
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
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

    fn zip_with(path: &Path, build: impl FnOnce(&mut zip::ZipWriter<std::fs::File>)) {
        let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
        build(&mut zip);
        zip.finish().unwrap();
    }

    // Issue 17 item 5: a symlinked binary or design point was followed out of the archive.
    #[test]
    fn symlink_entries_are_refused_and_nothing_is_written() {
        let dir = TempDir::new("archive-test").unwrap();
        let path = dir.path().join("link.fmu");
        let options = zip::write::SimpleFileOptions::default();
        zip_with(&path, |zip| {
            zip.start_file(MODEL_DESCRIPTION, options).unwrap();
            zip.write_all(b"<x/>").unwrap();
            zip.add_symlink("binaries/linux64/m.so", "/usr/lib/libc.so.6", options)
                .unwrap();
            zip.add_symlink(DESIGN_ENTRY, "/etc/passwd", options)
                .unwrap();
        });
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        let err = format!(
            "{:#}",
            Archive::open(&path).unwrap().extract(&out).unwrap_err()
        );
        assert!(err.contains("symbolic link"), "{err}");
        assert_eq!(
            std::fs::read_dir(&out).unwrap().count(),
            0,
            "nothing extracted"
        );
    }

    #[test]
    fn entries_leaving_the_extraction_folder_are_refused() {
        for name in ["../evil.so", "a/../../evil.so", "/tmp/evil.so", "./../evil"] {
            let dir = TempDir::new("archive-test").unwrap();
            let path = dir.path().join("slip.fmu");
            zip_with(&path, |zip| {
                zip.start_file(name, zip::write::SimpleFileOptions::default())
                    .unwrap();
                zip.write_all(b"x").unwrap();
            });
            let out = dir.path().join("out");
            std::fs::create_dir(&out).unwrap();
            let err = format!(
                "{:#}",
                Archive::open(&path).unwrap().extract(&out).unwrap_err()
            );
            assert!(
                err.contains("leaves the extraction folder"),
                "{name}: {err}"
            );
            assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "{name}");
        }
    }

    #[test]
    fn a_plain_archive_extracts_with_its_folders() {
        let dir = TempDir::new("archive-test").unwrap();
        let path = dir.path().join("ok.fmu");
        let entries = vec![
            (MODEL_DESCRIPTION.to_string(), b"<x/>".to_vec()),
            (DESIGN_ENTRY.to_string(), b"{}".to_vec()),
        ];
        write_zip_atomically(&path, &entries).unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        Archive::open(&path).unwrap().extract(&out).unwrap();
        assert_eq!(std::fs::read(out.join(DESIGN_ENTRY)).unwrap(), b"{}");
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
