//! Inline kernels: a block's outputs or derivatives stated at compile time as short affine programs over
//! its inputs, states and parameters, which the engine runs in a tight loop instead of calling the block.
//!
//! Most blocks of a control diagram are a line of arithmetic (a gain, a sum, an integrator's output, a
//! transfer function's `C x + D u`). Calling each through [`Block::outputs`] costs a virtual call, a
//! context and several indirections per block and stage, which is most of the engine's per-block
//! overhead. A block that can say what it computes as *affine expressions* does so in
//! [`Block::kernel`]; the compiler resolves every input element to the signal it comes from, every
//! parameter to its place in the context's parameter buffer (so `--set` and sweeps still apply), and
//! stores the result as a flat list of operations. Consecutive kernel blocks of the continuous output order
//! run as one batch.
//!
//! The contract is strict: a kernel computes **bitwise** what the block's `outputs` (or `derivatives`)
//! would, in every context, with the same operations in the same order. A block whose result depends on
//! anything else (the major-step flag, sample hits, a mode, a nonlinearity the operations below cannot
//! state) declares no kernel. `DiagramBuilder::inline_kernels(false)` turns them off, and the tests run
//! models both ways and compare every logged value bit for bit.
//!
//! Each operation computes `acc = init + c₁ s₁ + c₂ s₂ + …` (in that order, rounding after each step), then
//! applies its [`Post`] step, and stores `acc` in one output element or state derivative.
//!
//! [`Block::kernel`]: crate::Block::kernel
//! [`Block::outputs`]: crate::Block::outputs

use std::collections::HashMap;

use crate::context::Bufs;
use crate::model::{Gather, Pin};

const KIND_SHIFT: u32 = 30;
const INDEX_MASK: u32 = (1 << KIND_SHIFT) - 1;
const Y: u32 = 0;
const X: u32 = 1;
const XD: u32 = 2;
const WORK: u32 = 3;

/// A value a kernel reads: one element of an input, a continuous or discrete state, or the work vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Src(u32);

impl Src {
    fn new(kind: u32, index: usize) -> Option<Src> {
        u32::try_from(index)
            .ok()
            .filter(|&i| i <= INDEX_MASK)
            .map(|i| Src((kind << KIND_SHIFT) | i))
    }
}

/// A coefficient: an element of one of the block's parameters (read from the run's parameter buffer, so a
/// value set before the run applies), or a literal fixed at compile time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Coef(Lit);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Lit {
    Param(u32),
    Value(u64),
}

/// What an operation does with its affine sum before storing it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Post {
    /// Store the sum.
    None,
    /// `acc.max(lo).min(hi)` (Rust's `f64::max`/`min`: a NaN bound is ignored).
    Clamp {
        /// Lower bound.
        lo: Coef,
        /// Upper bound.
        hi: Coef,
    },
    /// Ignore the sum: `if cond > 0.5 { on } else { off }` (a flag kept in a state or the work vector).
    Select {
        /// The flag.
        cond: Src,
        /// Value when the flag is set.
        on: Coef,
        /// Value when it is not.
        off: Coef,
    },
}

/// One affine expression: `init + Σ coef·src`, summed left to right, then `post`.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    /// Start value of the sum. `-0.0` is the exact additive identity (`-0.0 + v == v` bit for bit, also for
    /// `v = ±0`), which is what `iter().sum()` and a lone product give; `0.0` matches `let mut s = 0.0`.
    pub init: f64,
    /// Terms in summation order.
    pub terms: Vec<(Coef, Src)>,
    /// The step after the sum.
    pub post: Post,
}

impl Affine {
    /// `-0.0 + Σ terms`: a lone product, or `iter().sum()`.
    pub fn sum(terms: Vec<(Coef, Src)>) -> Affine {
        Affine {
            init: -0.0,
            terms,
            post: Post::None,
        }
    }
}

/// Compiled form of one operation: where it stores, and what it computes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KOp {
    pub dst: u32,
    pub code: Code,
}

/// An operation's shape. The common ones carry their operands inline and run without a loop or a
/// per-term dispatch on the source kind; each is bitwise the general form of the same expression.
#[derive(Clone, Copy, Debug)]
// An explicit tag (no niche in `General`): the dispatch is one load and an indirect jump.
#[repr(u32)]
pub(crate) enum Code {
    /// `-0.0 + 1·y[s]`, which is `y[s]`.
    CopySignal(u32),
    /// `-0.0 + 1·x[s]`, which is `x[s]`.
    CopyState(u32),
    /// `-0.0 + p[c]·y[s]`, which is `p[c]·y[s]`.
    Scale(u32, u32),
    /// `-0.0 + p[c₁]·y[s₁] + p[c₂]·y[s₂]`.
    Sum2(u32, u32, u32, u32),
    /// `CopySignal` of the value the previous operation of a batch just stored (kept in a register).
    CopyPrev,
    /// `Scale` of the previous operation's value.
    ScalePrev(u32),
    /// `Sum2` with one term on the previous operation's value: `p[c]·prev + p[c₂]·y[s₂]` (the two
    /// products in either order give the same sum).
    Sum2Prev(u32, u32, u32),
    /// Anything else.
    General(General),
}

/// The general operation: terms `t0..t1` of the model's term list.
#[derive(Clone, Copy, Debug)]
pub(crate) struct General {
    pub init: f64,
    pub t0: u32,
    pub t1: u32,
    /// `init` is `-0.0` and there is a term: the sum starts at the first product (`-0.0 + v == v`).
    pub lead: bool,
    /// Every term reads the signal buffer (no per-term dispatch).
    pub signals: bool,
    pub post: KPost,
}

/// The step after the sum.
#[derive(Clone, Copy, Debug)]
pub(crate) enum KPost {
    None,
    Clamp(u32, u32),
    Select(u32, u32, u32),
}

/// Compiled form of one term: a source and an index into the parameter buffer.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KTerm {
    pub src: u32,
    pub coef: u32,
}

/// What [`crate::Block::kernel`] is given: the block's resolved layout, and where to state its expressions.
/// Every index is checked; a wrong one drops the kernel (the block is then called as usual) and is
/// reported by [`KernelBuilder::is_valid`].
#[derive(Debug)]
pub struct KernelBuilder<'a> {
    pub(crate) pins: &'a [Pin],
    pub(crate) gathers: &'a [Gather],
    pub(crate) input_widths: &'a [usize],
    pub(crate) out_ports: &'a [(usize, usize)],
    pub(crate) pars: &'a [(usize, usize)],
    pub(crate) x: (usize, usize),
    pub(crate) xd: (usize, usize),
    pub(crate) work: (usize, usize),
    pub(crate) outs: Vec<Option<Affine>>,
    pub(crate) ders: Vec<Option<Affine>>,
    pub(crate) valid: bool,
    pub(crate) nothing: bool,
    /// Signal index of the block's first intermediate value (hidden slots after the model's signals).
    pub(crate) scratch_base: usize,
    pub(crate) scratch: Vec<Affine>,
}

impl<'a> KernelBuilder<'a> {
    fn fail<T>(&mut self) -> Option<T> {
        self.valid = false;
        None
    }

    /// Widths of the inputs.
    pub fn input_widths(&self) -> &[usize] {
        self.input_widths
    }

    /// Width of output port `port` (0 if there is no such port).
    pub fn output_width(&self, port: usize) -> usize {
        self.out_ports.get(port).map_or(0, |&(a, b)| b - a)
    }

    /// Number of continuous states.
    pub fn n_states(&self) -> usize {
        self.x.1 - self.x.0
    }

    /// Length of parameter `i` (0 if there is no such parameter).
    pub fn param_len(&self, i: usize) -> usize {
        self.pars.get(i).map_or(0, |&(a, b)| b - a)
    }

    /// Element `elem` of input `port`, resolved to the signal it is read from.
    pub fn input(&mut self, port: usize, elem: usize) -> Src {
        self.try_input(port, elem)
            .or_else(|| self.fail())
            .unwrap_or(Src(0))
    }

    fn try_input(&self, port: usize, elem: usize) -> Option<Src> {
        let p = *self.pins.get(port)?;
        let i = p.a + elem;
        if i >= p.b {
            return None;
        }
        if p.direct {
            return Src::new(Y, i);
        }
        // Gathered: find the copy that fills this input element.
        self.gathers
            .iter()
            .find(|c| c.dst <= i && i < c.dst + c.len)
            .and_then(|c| Src::new(Y, c.src + (i - c.dst)))
    }

    fn local(&mut self, kind: u32, range: (usize, usize), i: usize) -> Src {
        match (range.0 + i < range.1).then(|| Src::new(kind, range.0 + i)) {
            Some(Some(s)) => s,
            _ => self.fail().unwrap_or(Src(0)),
        }
    }

    /// Continuous state `i`.
    pub fn state(&mut self, i: usize) -> Src {
        self.local(X, self.x, i)
    }

    /// Discrete state `i`.
    pub fn discrete_state(&mut self, i: usize) -> Src {
        self.local(XD, self.xd, i)
    }

    /// Element `i` of the work vector.
    pub fn work(&mut self, i: usize) -> Src {
        self.local(WORK, self.work, i)
    }

    /// Element `elem` of parameter `i`.
    pub fn param(&mut self, i: usize, elem: usize) -> Coef {
        match self.pars.get(i) {
            Some(&(a, b)) if a + elem < b && a + elem <= INDEX_MASK as usize => {
                Coef(Lit::Param((a + elem) as u32))
            }
            _ => self.fail().unwrap_or(Coef(Lit::Value(0))),
        }
    }

    /// A literal coefficient (a value fixed when the block was built, not a tunable parameter).
    pub fn literal(&self, v: f64) -> Coef {
        Coef(Lit::Value(v.to_bits()))
    }

    /// States element `elem` of output port `port`.
    pub fn output(&mut self, port: usize, elem: usize, e: Affine) {
        match self.out_ports.get(port) {
            Some(&(a, b)) if a + elem < b => self.outs[a + elem] = Some(e),
            _ => self.valid = false,
        }
    }

    /// States the derivative of continuous state `i`.
    pub fn derivative(&mut self, i: usize, e: Affine) {
        match self.ders.get_mut(i) {
            Some(d) => *d = Some(e),
            None => self.valid = false,
        }
    }

    /// Declares an intermediate value and returns it as a source. `e` is computed in the outputs pass, before
    /// the block's outputs, into a hidden signal slot. The block's outputs, and its derivatives (which the
    /// engine always computes after the outputs at the same time and state), can then read it. It is for
    /// formulas that nest a product around a sum, such as `n (k e − x)`, which one sum of products cannot
    /// state with the same rounding. A block with intermediate values must state all its outputs.
    pub fn scratch(&mut self, e: Affine) -> Src {
        let i = self.scratch_base + self.scratch.len();
        self.scratch.push(e);
        Src::new(Y, i).or_else(|| self.fail()).unwrap_or(Src(0))
    }

    /// Declares that the block's `outputs` and `derivatives` compute nothing: a sink whose inputs the engine
    /// logs, or a terminator. The engine then never calls them, and a diagram of inline blocks and such sinks
    /// runs on the inline step loop ([`crate::Model::inline_step_loop`]). Only a block with no outputs and no
    /// continuous states can declare it; for any other block the declaration drops the kernel.
    pub fn computes_nothing(&mut self) {
        if self.outs.is_empty() && self.ders.is_empty() {
            self.nothing = true;
        } else {
            self.valid = false;
        }
    }

    /// Whether every index given so far was in range.
    pub fn is_valid(&self) -> bool {
        self.valid
    }
}

/// The compiled kernels of a model: operations and their terms.
#[derive(Debug, Default)]
pub(crate) struct Kernels {
    pub ops: Vec<KOp>,
    pub terms: Vec<KTerm>,
}

/// The literal coefficients gathered while compiling, each value once (appended to the parameter
/// buffer afterwards; only compilation needs the index).
#[derive(Debug, Default)]
pub(crate) struct Literals {
    pub values: Vec<f64>,
    index: HashMap<u64, usize>,
}

impl Kernels {
    /// Compiles `exprs` (destination offset `base` + position) into operations; literals go to `lits`,
    /// whose first value will sit at parameter index `lit_base`. Returns the operations' range.
    pub fn push(
        &mut self,
        exprs: &[Option<Affine>],
        base: usize,
        lits: &mut Literals,
        lit_base: usize,
    ) -> Option<(u32, u32)> {
        let Literals { values, index } = lits;
        let mut coef = |c: Coef| -> Option<u32> {
            match c.0 {
                Lit::Param(i) => Some(i),
                Lit::Value(bits) => {
                    let k = *index.entry(bits).or_insert_with(|| {
                        values.push(f64::from_bits(bits));
                        values.len() - 1
                    });
                    u32::try_from(lit_base + k)
                        .ok()
                        .filter(|&i| i <= INDEX_MASK)
                }
            }
        };
        let op0 = self.ops.len();
        let term0 = self.terms.len();
        let mut fail = false;
        for (k, e) in exprs.iter().enumerate() {
            let Some(e) = e else {
                fail = true;
                break;
            };
            let signals = e.terms.iter().all(|(_, s)| s.0 >> KIND_SHIFT == Y);
            let lead = e.init.to_bits() == (-0.0f64).to_bits() && !e.terms.is_empty();
            let post = match e.post {
                Post::None => Some(KPost::None),
                Post::Clamp { lo, hi } => coef(lo).zip(coef(hi)).map(|(l, h)| KPost::Clamp(l, h)),
                Post::Select { cond, on, off } => coef(on)
                    .zip(coef(off))
                    .map(|(a, b)| KPost::Select(cond.0, a, b)),
            };
            let one = 1.0f64.to_bits();
            let code = match (post, lead, e.terms.as_slice()) {
                (Some(KPost::None), true, [(Coef(Lit::Value(v)), s)])
                    if *v == one && s.0 >> KIND_SHIFT == Y =>
                {
                    Some(Code::CopySignal(s.0))
                }
                (Some(KPost::None), true, [(Coef(Lit::Value(v)), s)])
                    if *v == one && s.0 >> KIND_SHIFT == X =>
                {
                    Some(Code::CopyState(s.0 & INDEX_MASK))
                }
                (Some(KPost::None), true, [(c, s)]) if signals => {
                    coef(*c).map(|c| Code::Scale(c, s.0))
                }
                (Some(KPost::None), true, [(c1, s1), (c2, s2)]) if signals => coef(*c1)
                    .zip(coef(*c2))
                    .map(|(c1, c2)| Code::Sum2(c1, s1.0, c2, s2.0)),
                (Some(post), _, _) => {
                    let t0 = self.terms.len() as u32;
                    for &(c, s) in &e.terms {
                        match coef(c) {
                            Some(ci) => self.terms.push(KTerm { src: s.0, coef: ci }),
                            None => fail = true,
                        }
                    }
                    Some(Code::General(General {
                        init: e.init,
                        t0,
                        t1: self.terms.len() as u32,
                        lead,
                        signals,
                        post,
                    }))
                }
                (None, _, _) => None,
            };
            match (code, u32::try_from(base + k)) {
                (Some(code), Ok(dst)) => self.ops.push(KOp { dst, code }),
                _ => fail = true,
            }
        }
        if fail {
            self.ops.truncate(op0);
            self.terms.truncate(term0);
            return None;
        }
        Some((op0 as u32, self.ops.len() as u32))
    }
}

/// The buffers a kernel reads besides its destination.
pub(crate) struct Reads<'a> {
    pub x: &'a [f64],
    pub xd: &'a [f64],
    pub work: &'a [f64],
    pub p: &'a [f64],
}

impl<'a> Reads<'a> {
    /// The states `x` and the context's discrete states, work and parameters.
    #[inline(always)]
    pub fn of(x: &'a [f64], b: &'a Bufs) -> Self {
        Reads {
            x,
            xd: &b.xd,
            work: &b.work,
            p: &b.p,
        }
    }
}

#[inline(always)]
fn read(s: u32, y: &[f64], r: &Reads<'_>) -> f64 {
    let i = (s & INDEX_MASK) as usize;
    match s >> KIND_SHIFT {
        Y => y[i],
        X => r.x[i],
        XD => r.xd[i],
        _ => r.work[i],
    }
}

#[inline(always)]
fn eval(code: &Code, terms: &[KTerm], y: &[f64], r: &Reads<'_>, prev: f64) -> f64 {
    let p = r.p;
    let g = match code {
        Code::CopyPrev => return prev,
        Code::ScalePrev(c) => return p[*c as usize] * prev,
        Code::Sum2Prev(c1, c2, s2) => {
            return p[*c1 as usize] * prev + p[*c2 as usize] * y[*s2 as usize];
        }
        Code::CopySignal(s) => return y[*s as usize],
        Code::CopyState(s) => return r.x[*s as usize],
        Code::Scale(c, s) => return p[*c as usize] * y[*s as usize],
        Code::Sum2(c1, s1, c2, s2) => {
            return p[*c1 as usize] * y[*s1 as usize] + p[*c2 as usize] * y[*s2 as usize];
        }
        Code::General(g) => g,
    };
    let mut terms = &terms[g.t0 as usize..g.t1 as usize];
    let mut acc = g.init;
    if g.lead {
        // `-0.0 + v` is `v`: start at the first product.
        let t = terms[0];
        acc = p[t.coef as usize] * read(t.src, y, r);
        terms = &terms[1..];
    }
    if g.signals {
        // Kind bits 0: the source is the signal index itself.
        for t in terms {
            acc += p[t.coef as usize] * y[t.src as usize];
        }
    } else {
        for t in terms {
            acc += p[t.coef as usize] * read(t.src, y, r);
        }
    }
    match g.post {
        KPost::None => acc,
        KPost::Clamp(lo, hi) => acc.max(p[lo as usize]).min(p[hi as usize]),
        KPost::Select(c, on, off) => {
            if read(c, y, r) > 0.5 {
                p[on as usize]
            } else {
                p[off as usize]
            }
        }
    }
}

/// Rewrites a batch of output operations (in evaluation order) so that an operand the previous operation
/// just stored is taken from a register instead of reloaded from the signal buffer: a shorter critical
/// path through chains of simple blocks. The values are the same.
pub(crate) fn chain(ops: &mut [KOp]) {
    for i in 1..ops.len() {
        let prev = ops[i - 1].dst;
        ops[i].code = match ops[i].code {
            Code::CopySignal(s) if s == prev => Code::CopyPrev,
            Code::Scale(c, s) if s == prev => Code::ScalePrev(c),
            Code::Sum2(c1, s1, c2, s2) if s1 == prev => Code::Sum2Prev(c1, c2, s2),
            Code::Sum2(c1, s1, c2, s2) if s2 == prev => Code::Sum2Prev(c2, c1, s1),
            code => code,
        };
    }
}

/// Runs output operations: each writes one element of the signal buffer `y`, which later ones may read.
#[inline(always)]
pub(crate) fn run_outputs(ops: &[KOp], terms: &[KTerm], y: &mut [f64], r: &Reads<'_>) {
    let mut prev = 0.0;
    for op in ops {
        let v = eval(&op.code, terms, y, r, prev);
        y[op.dst as usize] = v;
        prev = v;
    }
}

/// Runs derivative operations into `dx` (indexed by absolute state).
#[inline(always)]
pub(crate) fn run_derivatives(
    ops: &[KOp],
    terms: &[KTerm],
    dx: &mut [f64],
    y: &[f64],
    r: &Reads<'_>,
) {
    for op in ops {
        // Derivative batches are not chained: `prev` is never read.
        dx[op.dst as usize] = eval(&op.code, terms, y, r, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::block::{Block, BlockError, Cx, Interface, Layout, Outputs, PortDecl, Width};
    use crate::{Context, DiagramBuilder, Endpoint, Method, SampleTime, SimOptions, SolverOptions};
    use crate::{sim::RunOutcome, simulate};

    /// `y = [0.5 + k₀u₀ + k₁u₁, clamp(x, −1, 1)]`, `ẋ = u₀ − x`; with `bad`, its kernel names an input
    /// port it does not have.
    #[derive(Debug)]
    struct Lin {
        bad: bool,
    }

    impl Block for Lin {
        fn interface(&self) -> Interface {
            Interface::new(
                vec![PortDecl::input("u", Width::Fixed(2), true)],
                vec![PortDecl::output("y", Width::Fixed(2))],
            )
            .sample_time(SampleTime::Continuous)
            .param("k", vec![2.0, -3.0])
        }

        fn configure(&self, _: &[usize]) -> Result<Layout, String> {
            Ok(Layout::outputs(vec![2]).continuous("x", 1))
        }

        fn kernel(&self, kb: &mut KernelBuilder<'_>) {
            let (k0, k1) = (kb.param(0, 0), kb.param(0, 1));
            let (u0, u1) = (kb.input(0, 0), kb.input(if self.bad { 5 } else { 0 }, 1));
            let x = kb.state(0);
            let y0 = Affine {
                init: 0.5,
                terms: vec![(k0, u0), (k1, u1)],
                post: Post::None,
            };
            let one = kb.literal(1.0);
            let y1 = Affine {
                init: -0.0,
                terms: vec![(one, x)],
                post: Post::Clamp {
                    lo: kb.literal(-1.0),
                    hi: one,
                },
            };
            kb.output(0, 0, y0);
            kb.output(0, 1, y1);
            let d = Affine::sum(vec![(one, u0), (kb.literal(-1.0), x)]);
            kb.derivative(0, d);
        }

        fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
            let (u, k, x) = (cx.input(0), cx.param(0), cx.x()[0]);
            let y = y.port(0);
            y[0] = 0.5 + k[0] * u[0] + k[1] * u[1];
            // The kernel's clamp is max-then-min (NaN-tolerant), not `f64::clamp`.
            #[allow(clippy::manual_clamp)]
            let c = x.max(-1.0).min(1.0);
            y[1] = c;
            Ok(())
        }

        fn derivatives(&self, cx: &Cx<'_>, dx: &mut [f64]) -> Result<(), BlockError> {
            dx[0] = cx.input(0)[0] - cx.x()[0];
            Ok(())
        }
    }

    /// Outputs `[3t, −t]`: no kernel.
    #[derive(Debug)]
    struct Ramps;

    impl Block for Ramps {
        fn interface(&self) -> Interface {
            Interface::new(vec![], vec![PortDecl::output("y", Width::Fixed(2))])
                .sample_time(SampleTime::Continuous)
        }

        fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
            y.port(0).copy_from_slice(&[3.0 * cx.t(), -cx.t()]);
            Ok(())
        }
    }

    /// `lin` fed by the ramps swapped element by element (a gathered input), run with or without kernels.
    fn run(bad: bool, inline: bool, k: Option<[f64; 2]>) -> (Vec<String>, Vec<f64>, RunOutcome) {
        let mut b = DiagramBuilder::new();
        b.add("r", Box::new(Ramps));
        b.add("lin", Box::new(Lin { bad }));
        b.connect_str("r.y[1]", "lin.u[0]").unwrap();
        b.connect_str("r.y[0]", "lin.u[1]").unwrap();
        b.log(Endpoint::parse("lin.y").unwrap());
        b.inline_kernels(inline);
        let m = b.compile().unwrap();
        let names = m
            .inline_kernel_blocks()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut ctx = Context::new(&m);
        if let Some(k) = k {
            ctx.set_param(&m, "lin.k", &k).unwrap();
        }
        let opts = SimOptions {
            start_time: 0.0,
            stop_time: 2.0,
            solver: SolverOptions {
                method: Method::Rk4,
                step: Some(0.01),
                ..Default::default()
            },
            output_interval: Some(0.5),
        };
        let out = simulate(&m, &mut ctx, &opts, &mut ());
        let rec = ctx.recording();
        let data = (0..rec.len()).flat_map(|i| rec.row(i).to_vec()).collect();
        (names, data, out)
    }

    #[test]
    fn a_kernel_reads_gathered_inputs_parameters_states_and_literals() {
        let (names, fast, out) = run(false, true, None);
        assert!(out.is_ok());
        assert_eq!(names, ["lin"]);
        let (none, slow, _) = run(false, false, None);
        assert!(none.is_empty());
        assert_eq!(fast, slow);
        // By hand at t = 1 (row 2): u = [−t, 3t] = [−1, 3], y₀ = 0.5 + 2·(−1) − 3·3 = −10.5.
        assert_eq!(fast[4], -10.5);
        // ẋ = −t − x, x(0) = 0: x = 1 − t − e^(−t), so x(2) = −1 − e^(−2) = −1.135, clamped to −1.
        assert_eq!(fast[9], -1.0);
        // Before the clamp: x(1) = −e^(−1) (rk4 at h = 0.01: to 1e-9).
        assert!((fast[5] + (-1.0f64).exp()).abs() < 1e-9, "{}", fast[5]);
    }

    #[test]
    fn a_parameter_set_before_the_run_reaches_the_kernel() {
        let (_, fast, _) = run(false, true, Some([1.0, 1.0]));
        let (_, slow, _) = run(false, false, Some([1.0, 1.0]));
        assert_eq!(fast, slow);
        // t = 1: 0.5 + (−1) + 3.
        assert_eq!(fast[4], 2.5);
    }

    #[test]
    fn a_kernel_with_a_bad_index_is_dropped_and_the_block_called() {
        let (names, data, out) = run(true, true, None);
        assert!(out.is_ok());
        assert!(names.is_empty(), "{names:?}");
        assert_eq!(data, run(false, false, None).1);
    }

    #[test]
    fn literals_are_shared_and_shapes_classified() {
        let mut k = Kernels::default();
        let mut lits = Literals::default();
        let one = Coef(Lit::Value(1.0f64.to_bits()));
        let two = Coef(Lit::Value(2.0f64.to_bits()));
        let y3 = Src::new(Y, 3).unwrap();
        let x1 = Src::new(X, 1).unwrap();
        let exprs = vec![
            Some(Affine::sum(vec![(one, y3)])),
            Some(Affine::sum(vec![(one, x1)])),
            Some(Affine::sum(vec![(two, y3)])),
            Some(Affine::sum(vec![(two, y3), (one, y3)])),
            Some(Affine {
                init: 0.0,
                terms: vec![(one, y3)],
                post: Post::None,
            }),
        ];
        assert_eq!(k.push(&exprs, 10, &mut lits, 100), Some((0, 5)));
        // Copies need no coefficient; 2 comes first, then 1, each once.
        assert_eq!(lits.values, [2.0, 1.0]);
        let codes: Vec<_> = k.ops.iter().map(|o| (o.dst, o.code)).collect();
        assert!(matches!(codes[0], (10, Code::CopySignal(3))));
        assert!(matches!(codes[1], (11, Code::CopyState(1))));
        assert!(matches!(codes[2], (12, Code::Scale(100, 3))));
        assert!(matches!(codes[3], (13, Code::Sum2(100, 3, 101, 3))));
        // +0.0 as the start is not the identity: the general form keeps it.
        assert!(matches!(codes[4], (14, Code::General(g)) if !g.lead && g.init == 0.0));
        // Chained in this order, the operands stored by the op before come from a register.
        let mut batch = k.ops.clone();
        chain(&mut batch);
        let prev: Vec<_> = batch.iter().map(|o| o.code).collect();
        assert!(
            matches!(prev[0], Code::CopySignal(3)),
            "the first op has no predecessor"
        );
        assert!(
            matches!(prev[1], Code::CopyState(1)),
            "a state is not a stored signal"
        );
        assert!(
            matches!(prev[2], Code::Scale(100, 3)),
            "reads y[3], not y[11]"
        );
        let mut seq = vec![
            KOp {
                dst: 3,
                code: Code::CopyState(0),
            },
            KOp {
                dst: 4,
                code: Code::Scale(100, 3),
            },
            KOp {
                dst: 5,
                code: Code::Sum2(100, 3, 101, 4),
            },
            KOp {
                dst: 6,
                code: Code::CopySignal(5),
            },
        ];
        chain(&mut seq);
        assert!(matches!(seq[1].code, Code::ScalePrev(100)));
        assert!(matches!(seq[2].code, Code::Sum2Prev(101, 100, 3)));
        assert!(matches!(seq[3].code, Code::CopyPrev));
        // A missing expression: nothing is kept.
        assert_eq!(k.push(&[None], 0, &mut lits, 100), None);
        assert_eq!(k.ops.len(), 5);
    }
}
