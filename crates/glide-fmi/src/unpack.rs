//! An FMU on disk: the archive unpacked, streaming and within size limits, into a private temporary
//! directory (an unpredictable name, mode 0700, created atomically, removed when the `Fmu` is dropped on
//! every path), its model description, and the shared library for this platform (a copy per instance when
//! the FMU allows only one instance per process), which must lie inside that directory.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::FmiError;
use crate::ffi::Kind;
use crate::md::{ModelDescription, Version};

static NEXT: AtomicU64 = AtomicU64::new(0);

/// The largest modelDescription.xml read into memory (the largest real ones, with tens of thousands of
/// variables, are a few tens of megabytes).
pub const MAX_MODEL_DESCRIPTION: u64 = 128 << 20;

/// How much an FMU may unpack to: generous for real FMUs (a few hundred MB, a few thousand files), small
/// enough that a hostile archive (a ZIP bomb, entries that claim terabytes) ends in an error at once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The most bytes all entries may unpack to, in total.
    pub max_unpacked: u64,
    /// The most entries the archive may hold.
    pub max_entries: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_unpacked: 2 << 30,
            max_entries: 65_536,
        }
    }
}

/// The platform directory names of this machine, FMI 2 then FMI 3 style.
pub fn platform(v: Version) -> &'static str {
    match (v, std::env::consts::OS, std::env::consts::ARCH) {
        (Version::V2, "linux", "x86_64") => "linux64",
        (Version::V2, "linux", _) => "linux32",
        (Version::V2, "windows", "x86_64") => "win64",
        (Version::V2, "windows", _) => "win32",
        (Version::V2, "macos", _) => "darwin64",
        (Version::V3, "linux", "x86_64") => "x86_64-linux",
        (Version::V3, "linux", "aarch64") => "aarch64-linux",
        (Version::V3, "windows", "x86_64") => "x86_64-windows",
        (Version::V3, "macos", "aarch64") => "aarch64-darwin",
        (Version::V3, "macos", _) => "x86_64-darwin",
        _ => "unknown",
    }
}

fn lib_ext() -> &'static str {
    match std::env::consts::OS {
        "windows" => "dll",
        "macos" => "dylib",
        _ => "so",
    }
}

/// An unpacked FMU.
#[derive(Debug)]
pub struct Fmu {
    /// Where it came from.
    pub path: PathBuf,
    /// The temporary directory it is unpacked in.
    pub dir: PathBuf,
    /// Its model description.
    pub md: ModelDescription,
    /// Files in the archive.
    pub files: Vec<String>,
    /// Owns `dir`: removes it when the `Fmu` is dropped.
    _temp: tempfile::TempDir,
}

impl Fmu {
    /// Reads and unpacks `path` within the default [`Limits`].
    pub fn open(path: &Path) -> Result<Fmu, FmiError> {
        Fmu::open_with(path, Limits::default())
    }

    /// Reads and unpacks `path` within `limits`: the archive's declared sizes and entry count are checked
    /// before anything is written, entries overlapping in the archive are refused, and each entry is
    /// inflated straight into its file, never past its declared size, and checked against its CRC-32.
    pub fn open_with(path: &Path, limits: Limits) -> Result<Fmu, FmiError> {
        let shown = path.display().to_string();
        let fail = |m: String| FmiError::new(&shown, "unpack", m);
        let not_zip = |e: &dyn std::fmt::Display| {
            fail(format!(
                "not a readable ZIP archive: {}",
                e.to_string().lines().next().unwrap_or_default()
            ))
        };
        let file = std::fs::File::open(path).map_err(|e| fail(format!("cannot read: {e}")))?;
        if !file.metadata().map(|m| m.is_file()).unwrap_or(false) {
            return Err(fail("not a regular file".into()));
        }
        let mut zip =
            zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| not_zip(&e))?;
        let entries = check_archive(&mut zip, limits).map_err(fail)?;
        let prefix = format!("glide-fmu-{}-", std::process::id());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix);
        // Only this user may list or write it (the default would follow the umask, often 0755).
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o700));
        }
        let dir = builder
            .tempdir()
            .map_err(|e| fail(format!("cannot create a temporary directory: {e}")))?;
        // From here the directory is removed on every path: by `TempDir` until the `Fmu` owns it.
        let mut files = Vec::with_capacity(entries.len());
        for (i, rel) in entries {
            let mut f = zip.by_index(i).map_err(|e| not_zip(&e))?;
            let name = f.name().map_err(|e| not_zip(&e))?.to_string();
            let Some(rel) = rel else { continue };
            let target = dir.path().join(&rel);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent)
                    .map_err(|e| fail(format!("cannot create {}: {e}", parent.display())))?;
            }
            // A new file (never an existing one, never through a link), written as it is inflated.
            let mut out = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&target)
                .map_err(|e| fail(format!("cannot write `{name}`: {e}")))?;
            let declared = f.size();
            let copied = std::io::copy(&mut (&mut f).take(declared + 1), &mut out)
                .map_err(|e| not_zip(&format!("`{name}`: {e}")))?;
            if copied != declared {
                return Err(not_zip(&format!(
                    "`{name}` inflates to more than the {declared} bytes it declares"
                )));
            }
            // At the end of the entry the reader compares its CRC-32 (a read past the end reports it).
            let mut rest = [0u8; 1];
            f.read(&mut rest)
                .map_err(|e| not_zip(&format!("`{name}`: {e}")))?;
            out.flush()
                .map_err(|e| fail(format!("cannot write `{name}`: {e}")))?;
            files.push(name);
        }
        let md_path = dir.path().join("modelDescription.xml");
        if !md_path.is_file() {
            return Err(fail("the archive has no modelDescription.xml".into()));
        }
        // Its size is at most MAX_MODEL_DESCRIPTION: `check_archive` bounds what it declares, the copy what it is.
        let text = std::fs::read(&md_path)
            .map_err(|e| fail(format!("cannot read modelDescription.xml: {e}")))?;
        let md = ModelDescription::parse(&String::from_utf8_lossy(&text))
            .map_err(|m| FmiError::new(&shown, "modelDescription.xml", m))?;
        std::fs::create_dir_all(dir.path().join("resources")).ok();
        Ok(Fmu {
            path: path.to_path_buf(),
            dir: dir.path().to_path_buf(),
            md,
            files,
            _temp: dir,
        })
    }

    /// The model identifier of `kind`, or an error listing what the FMU offers.
    pub fn identifier(&self, kind: Kind) -> Result<&str, FmiError> {
        let i = match kind {
            Kind::CoSimulation => self.md.co_simulation.as_ref(),
            Kind::ModelExchange => self.md.model_exchange.as_ref(),
        };
        i.map(|i| i.model_identifier.as_str()).ok_or_else(|| {
            let offers: Vec<&str> = [
                self.md.co_simulation.as_ref().map(|_| "CoSimulation"),
                self.md.model_exchange.as_ref().map(|_| "ModelExchange"),
            ]
            .into_iter()
            .flatten()
            .collect();
            FmiError::new(
                &self.md.model_name,
                "interface",
                format!(
                    "the FMU has no {kind:?} interface (it offers {})",
                    offers.join(" and ")
                ),
            )
        })
    }

    /// The shared library for `kind` on this platform; with `copy`, a private copy for one instance.
    pub fn library(&self, kind: Kind, copy: bool) -> Result<PathBuf, FmiError> {
        let id = self.identifier(kind)?;
        // The identifier names a file: one path component, nothing that leaves the directory.
        if id.is_empty() || id == "." || id == ".." || id.contains(['/', '\\', '\0', ':']) {
            return Err(FmiError::new(
                &self.md.model_name,
                "modelIdentifier",
                format!("{id:?} is not a file name (no path separators, `..` or NUL)"),
            ));
        }
        let plat = platform(self.md.version);
        let rel = format!("binaries/{plat}/{id}.{}", lib_ext());
        let p = self.dir.join(&rel);
        // What is loaded lies inside the unpacked archive (a regular file, not a link out of it).
        let inside = std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file())
            && p.canonicalize()
                .is_ok_and(|c| self.dir.canonicalize().is_ok_and(|d| c.starts_with(d)));
        if p.exists() && !inside {
            return Err(FmiError::new(
                &self.md.model_name,
                "binary",
                format!("{rel} is not a regular file inside the unpacked FMU"),
            ));
        }
        if !p.exists() {
            let have = ModelDescription::platforms(&self.files);
            return Err(FmiError::new(
                &self.md.model_name,
                "binary",
                format!(
                    "no binary for this platform ({rel}); the FMU has binaries for: {}",
                    if have.is_empty() {
                        "none (a source-only FMU)".into()
                    } else {
                        have.join(", ")
                    }
                ),
            ));
        }
        if !copy {
            return Ok(p);
        }
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let q = self
            .dir
            .join(format!("binaries/{plat}/{id}-instance{n}.{}", lib_ext()));
        std::fs::copy(&p, &q).map_err(|e| {
            FmiError::new(
                &self.md.model_name,
                "binary",
                format!("cannot copy {}: {e}", p.display()),
            )
        })?;
        Ok(q)
    }

    /// The resources directory.
    pub fn resources(&self) -> PathBuf {
        self.dir.join("resources")
    }
}

/// Checks an archive before anything is unpacked: the entry count and the declared sizes against
/// `limits`, no two entries sharing bytes of the archive (a ZIP bomb's trick), every name a relative path
/// inside the directory. Gives each entry's index and where it goes (`None`: a directory entry).
fn check_archive<R: std::io::Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    limits: Limits,
) -> Result<Vec<(usize, Option<PathBuf>)>, String> {
    if zip.len() > limits.max_entries {
        return Err(format!(
            "the archive has {} entries, over the limit of {}",
            zip.len(),
            limits.max_entries
        ));
    }
    let mut total: u64 = 0;
    let mut spans = Vec::with_capacity(zip.len());
    let mut out = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let f = zip
            .by_index_raw(i)
            .map_err(|e| format!("not a readable ZIP archive: {e}"))?;
        let name = f
            .name()
            .map_err(|e| format!("not a readable ZIP archive: {e}"))?
            .to_string();
        if f.encrypted() {
            return Err(format!("not a readable ZIP archive: `{name}` is encrypted"));
        }
        total = total.saturating_add(f.size());
        if total > limits.max_unpacked {
            return Err(format!(
                "the archive unpacks to more than the limit of {} bytes (`{name}` alone declares {})",
                limits.max_unpacked,
                f.size()
            ));
        }
        // Its copy is cut at the size it declares, so the declared size bounds what is read into memory.
        if name == "modelDescription.xml" && f.size() > MAX_MODEL_DESCRIPTION {
            return Err(format!(
                "modelDescription.xml declares {} bytes; at most {MAX_MODEL_DESCRIPTION} are read",
                f.size()
            ));
        }
        let start = f.header_start();
        let end = f
            .data_start()
            .unwrap_or(start)
            .saturating_add(f.compressed_size());
        spans.push((start, end, name.clone()));
        // No absolute paths, no `..`, no NUL: the entry stays inside the directory.
        let unsafe_name = name.starts_with('/')
            || name.starts_with('\\')
            || name.contains('\0')
            || name.split(['/', '\\']).any(|c| c == "..")
            || name.contains(':');
        if unsafe_name {
            return Err(format!("unsafe path `{name}` in the archive"));
        }
        let rel = if f.is_dir() {
            None
        } else {
            Some(PathBuf::from(name.replace('\\', "/")))
        };
        out.push((i, rel));
    }
    spans.sort();
    for w in spans.windows(2) {
        if w[1].0 < w[0].1 {
            return Err(format!(
                "not a readable ZIP archive: entries `{}` and `{}` overlap",
                w[0].2, w[1].2
            ));
        }
    }
    Ok(out)
}
