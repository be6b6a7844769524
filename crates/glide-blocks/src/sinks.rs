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

fn sink_interface(logs: bool) -> Interface {
    let f = Interface::new(vec![PortDecl::input("u", Width::Inherited, false)], vec![]);
    if logs { f.logging() } else { f }
}

/// Ends an unconnected output: accepts any signal and does nothing.
#[derive(Debug, Clone, Default)]
pub struct Terminator;

impl Block for Terminator {
    fn interface(&self) -> Interface {
        sink_interface(false)
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default())
    }

    fn outputs(&self, _cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }
}

pub(crate) fn terminator_doc() -> BlockDoc {
    BlockDoc {
        category: "Sinks",
        summary: "Terminates a signal that is not used elsewhere.",
        params: vec![],
        inputs: vec![PortDoc {
            name: "u",
            width: "any",
            meaning: "ignored",
        }],
        outputs: vec![],
        sample_time: "inherited",
        feedthrough: "none",
    }
}

pub(crate) fn build_terminator(_p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Terminator))
}

/// Prints the final values of its input after the run.
#[derive(Debug, Clone, Default)]
pub struct Display;

impl Block for Display {
    fn interface(&self) -> Interface {
        sink_interface(true)
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default())
    }

    fn outputs(&self, _cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }

    fn save(&self, log: &BlockLog<'_>, _dir: &Path) -> Result<Vec<PathBuf>, String> {
        if let (Some(&t), false) = (log.time.last(), log.is_empty()) {
            let row = log.row(log.len() - 1);
            for (name, v) in log.names.iter().zip(row) {
                println!(
                    "{}: {name} = {} (t = {})",
                    log.label,
                    fmt_number(*v),
                    fmt_number(t)
                );
            }
        }
        Ok(Vec::new())
    }
}

pub(crate) fn display_doc() -> BlockDoc {
    BlockDoc {
        category: "Sinks",
        summary: "Prints the last logged value of each input element to the terminal after the run.",
        params: vec![],
        inputs: vec![PortDoc {
            name: "u",
            width: "any",
            meaning: "values to show",
        }],
        outputs: vec![],
        sample_time: "inherited",
        feedthrough: "none",
    }
}

pub(crate) fn build_display(_p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Display))
}

/// Ends the run (normally, not as a failure) at the first major step where its input is nonzero.
#[derive(Debug, Clone, Default)]
pub struct Stop;

impl Block for Stop {
    fn interface(&self) -> Interface {
        Interface::new(vec![PortDecl::input("u", Width::Inherited, true)], vec![])
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default())
    }

    fn outputs(&self, cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        if cx.is_major() && cx.input(0).iter().any(|&v| v != 0.0) {
            return Err(BlockError::stop(format!(
                "stop requested at t = {}",
                cx.t()
            )));
        }
        Ok(())
    }
}

pub(crate) fn stop_doc() -> BlockDoc {
    BlockDoc {
        category: "Sinks",
        summary: "Ends the simulation normally at the first major step where its input is nonzero.",
        params: vec![],
        inputs: vec![PortDoc {
            name: "u",
            width: "any",
            meaning: "stop when nonzero",
        }],
        outputs: vec![],
        sample_time: "inherited",
        feedthrough: "u",
    }
}

pub(crate) fn build_stop(_p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Stop))
}

/// Fails the run when its input is zero at a major step.
#[derive(Debug, Clone, Default)]
pub struct Assertion {
    /// Message added to the failure.
    pub message: String,
}

impl Block for Assertion {
    fn interface(&self) -> Interface {
        Interface::new(vec![PortDecl::input("u", Width::Inherited, true)], vec![])
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default())
    }

    fn outputs(&self, cx: &Cx<'_>, _y: &mut Outputs<'_>) -> Result<(), BlockError> {
        if cx.is_major()
            && let Some(i) = cx.input(0).iter().position(|&v| v == 0.0)
        {
            let what = if self.message.is_empty() {
                String::new()
            } else {
                format!(": {}", self.message)
            };
            return Err(BlockError::new(format!(
                "assertion failed (element {i} of the input is zero){what}"
            )));
        }
        Ok(())
    }
}

pub(crate) fn assertion_doc() -> BlockDoc {
    BlockDoc {
        category: "Sinks",
        summary: "Fails the simulation, naming this block and the time, at the first major step where an element of \
                  its input is zero (feed it a comparison such as a Fcn `u[0] < 0.01`).",
        params: vec![ParamDoc {
            name: "message",
            kind: "string",
            default: "\"\"",
            units: "",
            meaning: "added to the failure message",
        }],
        inputs: vec![PortDoc {
            name: "u",
            width: "any",
            meaning: "must stay nonzero",
        }],
        outputs: vec![],
        sample_time: "inherited",
        feedthrough: "u",
    }
}

pub(crate) fn build_assertion(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Assertion {
        message: p.string("message")?.unwrap_or("").to_string(),
    }))
}
