//! An FMU on disk: the archive unpacked into a temporary directory (removed when dropped), its model
//! description, and the shared library for this platform (a copy per instance when the FMU allows only one
//! instance per process).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::FmiError;
use crate::ffi::Kind;
use crate::md::{ModelDescription, Version};

static NEXT: AtomicU64 = AtomicU64::new(0);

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
}

impl Fmu {
    /// Reads and unpacks `path`.
    pub fn open(path: &Path) -> Result<Fmu, FmiError> {
        let shown = path.display().to_string();
        let entries =
            crate::zipfile::read_file(path).map_err(|m| FmiError::new(&shown, "unpack", m))?;
        let files: Vec<String> = entries.iter().map(|e| e.name.clone()).collect();
        let md_text = entries
            .iter()
            .find(|e| e.name == "modelDescription.xml")
            .ok_or_else(|| {
                FmiError::new(
                    &shown,
                    "unpack",
                    "the archive has no modelDescription.xml".into(),
                )
            })?;
        let text = String::from_utf8_lossy(&md_text.data);
        let md = ModelDescription::parse(&text)
            .map_err(|m| FmiError::new(&shown, "modelDescription.xml", m))?;
        let dir = std::env::temp_dir().join(format!(
            "glide-fmu-{}-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed),
            md.model_name
                .chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .collect::<String>()
        ));
        let fmu = Fmu {
            path: path.to_path_buf(),
            dir,
            md,
            files,
        };
        for e in &entries {
            // No absolute paths or `..` out of the directory.
            if e.name.starts_with('/') || e.name.split('/').any(|c| c == "..") {
                return Err(FmiError::new(
                    &shown,
                    "unpack",
                    format!("unsafe path `{}` in the archive", e.name),
                ));
            }
            let p = fmu.dir.join(&e.name);
            if let Some(parent) = p.parent() {
                std::fs::create_dir_all(parent).map_err(|err| {
                    FmiError::new(
                        &shown,
                        "unpack",
                        format!("cannot create {}: {err}", parent.display()),
                    )
                })?;
            }
            std::fs::write(&p, &e.data).map_err(|err| {
                FmiError::new(
                    &shown,
                    "unpack",
                    format!("cannot write {}: {err}", p.display()),
                )
            })?;
        }
        std::fs::create_dir_all(fmu.dir.join("resources")).ok();
        Ok(fmu)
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
        let plat = platform(self.md.version);
        let rel = format!("binaries/{plat}/{id}.{}", lib_ext());
        let p = self.dir.join(&rel);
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

impl Drop for Fmu {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
