//! Discrete blocks: UnitDelay and ZeroOrderHold.

use glide_core::{
    Block, BlockDoc, BlockError, Cx, Interface, Layout, Outputs, ParamDoc, ParamError, Params,
    PortDecl, PortDoc, SampleTime, StateMut, Width,
};

use crate::{expand_width, sample_time, sample_time_doc};

/// `y[k] = x[k]`, `x[k+1] = u[k]`: delays its input by one sample.
#[derive(Debug, Clone)]
pub struct UnitDelay {
    /// Initial output (scalar or one per element).
    pub initial: Vec<f64>,
    /// Sample time; must resolve to a discrete rate.
    pub sample_time: SampleTime,
}

impl Block for UnitDelay {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![PortDecl::input("u", Width::Inherited, false)],
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
        .param("initial", self.initial.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        expand_width("`initial`", self.initial.len(), w[0])?;
        Ok(Layout::outputs(vec![w[0]]).discrete("x", w[0]))
    }

    fn assumed_input_widths(&self, _known: &[Option<usize>]) -> Option<Vec<usize>> {
        Some(vec![self.initial.len()])
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        let x0 = cx.param(0);
        for (i, x) in s.xd.iter_mut().enumerate() {
            *x = if x0.len() == 1 { x0[0] } else { x0[i] };
        }
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0).copy_from_slice(cx.xd());
        Ok(())
    }

    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        xd.copy_from_slice(cx.input(0));
        Ok(())
    }
}

pub(crate) fn unit_delay_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Delays its input by one sample period: y[k] = u[k-1], y[0] = initial.",
        params: vec![
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "output before the first update (tunable)",
            },
            sample_time_doc("-1 (must resolve to discrete)"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n (inherited)",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "input one sample ago",
        }],
        sample_time: "discrete: give `sample_time` or drive it from a discrete block",
        feedthrough: "none",
    }
}

pub(crate) fn build_unit_delay(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let initial = p.vector_or("initial", &[0.0])?;
    if initial.is_empty() || initial.iter().any(|x| !x.is_finite()) {
        return Err(ParamError::param(
            "initial",
            p.span("initial"),
            "must be one or more finite numbers",
        ));
    }
    let st = sample_time(p, SampleTime::Inherited)?;
    if matches!(st, SampleTime::Continuous | SampleTime::Constant) {
        return Err(ParamError::param(
            "sample_time",
            p.span("sample_time"),
            "a unit delay needs a discrete sample time",
        ));
    }
    Ok(Box::new(UnitDelay {
        initial,
        sample_time: st,
    }))
}

/// Samples its input at each hit and holds it until the next.
#[derive(Debug, Clone)]
pub struct ZeroOrderHold {
    /// Sample time; must be discrete.
    pub sample_time: SampleTime,
}

impl Block for ZeroOrderHold {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![PortDecl::input("u", Width::Inherited, true)],
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0).copy_from_slice(cx.input(0));
        Ok(())
    }
}

pub(crate) fn zoh_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Zero-order hold: samples its input at every sample hit and holds the value in between.",
        params: vec![sample_time_doc("required, discrete")],
        inputs: vec![PortDoc {
            name: "u",
            width: "n (inherited)",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "held sample",
        }],
        sample_time: "discrete",
        feedthrough: "u (at sample hits)",
    }
}

pub(crate) fn build_zoh(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    match p.sample_time_or("sample_time", SampleTime::Inherited)? {
        st @ SampleTime::Discrete { .. } => Ok(Box::new(ZeroOrderHold { sample_time: st })),
        _ => Err(ParamError::param(
            "sample_time",
            p.span("sample_time"),
            "a zero-order hold needs a discrete sample time, e.g. `sample_time: 0.001`",
        )),
    }
}
