//! A diagram's simulation settings while loading: `start_time`, `stop_time`, the `solver` and `output`
//! sections, and `algebraic_loops`, each checked with its position.

use super::*;

fn num(ctx: &mut Ctx<'_>, file: usize, n: Option<&Node>, what: &str) -> Option<f64> {
    let n = n?;
    match n.kind {
        Kind::Num(x) => Some(x),
        _ => {
            ctx.diags.push(Diagnostic::new(
                file,
                n.span,
                format!("`{what}` must be a number, found {}", n.describe()),
            ));
            None
        }
    }
}

/// The diagram's `algebraic_loops`: `"solve"` (Newton's method at every evaluation) or `"error"` (the
/// default: a loop is reported).
pub(super) fn algebraic_loops(ctx: &mut Ctx<'_>, file: usize, top: &Node) -> bool {
    let Some(n) = top.field("algebraic_loops") else {
        return false;
    };
    match &n.kind {
        Kind::Str(s) | Kind::Ident(s) if s == "solve" => true,
        Kind::Str(s) | Kind::Ident(s) if s == "error" => false,
        _ => {
            ctx.diags.push(Diagnostic::new(
                file,
                n.span,
                format!(
                    "`algebraic_loops` must be \"solve\" or \"error\", found {}",
                    n.describe()
                ),
            ));
            false
        }
    }
}

pub(super) fn sim_options(ctx: &mut Ctx<'_>, file: usize, top: &Node) -> SimOptions {
    let mut o = SimOptions::default();
    if let Some(t) = num(ctx, file, top.field("start_time"), "start_time") {
        o.start_time = t;
    }
    if let Some(t) = num(ctx, file, top.field("stop_time"), "stop_time") {
        o.stop_time = t;
    }
    if let Some(s) = top.field("solver") {
        match &s.kind {
            Kind::Struct(_, _) => {
                check_fields(
                    ctx,
                    file,
                    s,
                    "solver",
                    &[
                        "method",
                        "step",
                        "rel_tol",
                        "abs_tol",
                        "initial_step",
                        "max_step",
                        "min_step",
                        "zc_tol",
                        "analytic_jacobian",
                    ],
                );
                let mut so = SolverOptions::default();
                match s.field("analytic_jacobian").map(|n| (&n.kind, n.span)) {
                    None => {}
                    Some((Kind::Bool(b), _)) => so.analytic_jacobian = *b,
                    Some((_, span)) => ctx.diags.push(Diagnostic::new(
                        file,
                        span,
                        "`analytic_jacobian` must be true or false",
                    )),
                }
                if let Some(m) = s.field("method") {
                    match &m.kind {
                        Kind::Str(name) | Kind::Ident(name) => match name.parse::<Method>() {
                            Ok(me) => so.method = me,
                            Err(e) => ctx.diags.push(Diagnostic::new(file, m.span, e)),
                        },
                        _ => ctx.diags.push(Diagnostic::new(
                            file,
                            m.span,
                            "`method` must be a string such as \"ode45\"",
                        )),
                    }
                }
                so.step = num(ctx, file, s.field("step"), "step");
                so.initial_step = num(ctx, file, s.field("initial_step"), "initial_step");
                so.max_step = num(ctx, file, s.field("max_step"), "max_step");
                so.min_step = num(ctx, file, s.field("min_step"), "min_step");
                if let Some(v) = num(ctx, file, s.field("rel_tol"), "rel_tol") {
                    so.rel_tol = v;
                }
                if let Some(v) = num(ctx, file, s.field("abs_tol"), "abs_tol") {
                    so.abs_tol = v;
                }
                if let Some(v) = num(ctx, file, s.field("zc_tol"), "zc_tol") {
                    so.zc_tol = v;
                }
                if let Err(e) = so.validate() {
                    ctx.diags
                        .push(Diagnostic::new(file, s.span, format!("solver: {e}")));
                }
                o.solver = so;
            }
            _ => ctx.diags.push(Diagnostic::new(
                file,
                s.span,
                "`solver` must be `(method: \"ode45\", ...)`",
            )),
        }
    }
    if let Some(out) = top.field("output") {
        check_fields(ctx, file, out, "output", &["interval"]);
        o.output_interval = num(ctx, file, out.field("interval"), "interval");
        if let Some(i) = o.output_interval
            && !(i.is_finite() && i > 0.0)
        {
            ctx.diags.push(Diagnostic::new(
                file,
                out.span,
                format!("output interval must be > 0, got {i}"),
            ));
        }
    }
    if !(o.stop_time.is_finite() && o.start_time.is_finite() && o.stop_time >= o.start_time) {
        let span = top.field("stop_time").map_or(top.span, |n| n.span);
        ctx.diags.push(Diagnostic::new(
            file,
            span,
            format!(
                "stop_time {} must be finite and not before start_time {}",
                o.stop_time, o.start_time
            ),
        ));
    }
    o
}
