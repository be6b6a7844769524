//! Fuzz target: an FMU through `Fmu::open_with` (the ZIP reader, the archive checks and limits, unpacking
//! into a private directory, the model description) and the binary's path checks (`Fmu::library`); no
//! FMU code is loaded. The first byte chooses how the rest is used: an odd byte takes it as the whole
//! archive; an even one as the modelDescription.xml of a well-formed archive with a binary beside it,
//! so mutations reach the model description and the identifier checks instead of stopping at the ZIP
//! reader's first bytes.

use glide_fmi::zipfile::{Entry, write};
use glide_fmi::{Kind, Limits};

fn main() {
    let Ok(dir) = tempfile::tempdir() else {
        std::process::exit(70);
    };
    let path = dir.path().join("input.fmu");
    // Small limits keep each run fast; the limits themselves are what is checked.
    let limits = Limits {
        max_unpacked: 8 << 20,
        max_entries: 256,
    };
    glide_fuzz::fuzz(|input| {
        let Some((&mode, rest)) = input.split_first() else {
            return;
        };
        let archive = if mode & 1 == 1 {
            rest.to_vec()
        } else {
            write(&[
                Entry {
                    name: "modelDescription.xml".into(),
                    data: rest.to_vec(),
                },
                Entry {
                    name: "binaries/linux64/model.so".into(),
                    data: b"not a library".to_vec(),
                },
                Entry {
                    name: "binaries/x86_64-linux/model.so".into(),
                    data: b"not a library".to_vec(),
                },
            ])
        };
        if std::fs::write(&path, archive).is_err() {
            return;
        }
        if let Ok(fmu) = glide_fmi::Fmu::open_with(&path, limits) {
            for kind in [Kind::CoSimulation, Kind::ModelExchange] {
                let _ = fmu.library(kind, false);
            }
        }
    });
}
