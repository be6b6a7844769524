//! Sink blocks: Scope (logs its inputs on the output grid and writes them as CSV).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use glide_core::{
    Block, BlockDoc, BlockError, BlockLog, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    Params, PortDecl, PortDoc, Width,
};

/// Logs its inputs; after the run writes `time` and one column per signal element, named `block.port[i]` after
/// the signal's source.
#[derive(Debug, Clone)]
pub struct Scope {
    /// Number of input ports.
    pub inputs: usize,
    /// CSV file name inside the output directory (default: the block's name).
    pub file: Option<String>,
}

impl Block for Scope {
    fn interface(&self) -> Interface {
        let ins = (0..self.inputs)
            .map(|i| PortDecl::input(&format!("in{}", i + 1), Width::Inherited, false))
            .collect();
        Interface::new(ins, vec![]).logging()
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default())
    }

    fn outputs(&self, _cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }

    fn save(&self, log: &BlockLog<'_>, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let name = self
            .file
            .clone()
            .unwrap_or_else(|| format!("{}.csv", log.label.replace('/', "_")));
        let path = dir.join(name);
        write_csv(&path, log).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(vec![path])
    }
}

/// Formats a number so that it reads back exactly, without very long fixed-point strings.
pub fn fmt_number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Writes a log as CSV: `time`, then the group's columns.
pub fn write_csv(path: &Path, log: &BlockLog<'_>) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(BufWriter::new(File::create(path)?));
    let mut header = vec!["time".to_string()];
    header.extend(log.names.iter().cloned());
    w.write_record(&header)?;
    let mut rec = Vec::with_capacity(header.len());
    for i in 0..log.len() {
        rec.clear();
        rec.push(fmt_number(log.time[i]));
        rec.extend(log.row(i).iter().map(|&v| fmt_number(v)));
        w.write_record(&rec)?;
    }
    w.flush()?;
    Ok(())
}

pub(crate) fn scope_doc() -> BlockDoc {
    BlockDoc {
        category: "Sinks",
        summary: "Logs its inputs on the output grid and writes them to `<out>/<name>.csv`: a `time` column, then \
                  one column per signal element named after its source, `block.port[i]`. Results logged before \
                  a failure are written too.",
        params: vec![
            ParamDoc {
                name: "inputs",
                kind: "whole number",
                default: "1",
                units: "",
                meaning: "number of input ports in1, in2, ...",
            },
            ParamDoc {
                name: "file",
                kind: "string",
                default: "\"<name>.csv\"",
                units: "",
                meaning: "CSV file name in the output directory",
            },
        ],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "any (inherited)",
            meaning: "signals to log",
        }],
        outputs: vec![],
        sample_time: "inherited (logging follows the output grid)",
        feedthrough: "none",
    }
}

pub(crate) fn build_scope(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let inputs = p.count_or("inputs", 1)?;
    if inputs == 0 {
        return Err(ParamError::param(
            "inputs",
            p.span("inputs"),
            "must be at least 1",
        ));
    }
    let file = p.string("file")?.map(str::to_string);
    if let Some(f) = &file
        && (f.is_empty() || f.contains(['/', '\\']) || f.starts_with('.'))
    {
        return Err(ParamError::param(
            "file",
            p.span("file"),
            "must be a plain file name, e.g. \"tracking.csv\"",
        ));
    }
    Ok(Box::new(Scope { inputs, file }))
}
