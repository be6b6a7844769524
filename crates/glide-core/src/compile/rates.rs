//! Sample-time resolution: inherited rates propagated forward from sources and backward to destinations,
//! and the fundamental sample time of the discrete rates.

use super::Resolved;
use crate::block::{Block, Interface, Layout};
use crate::error::{CompileError, CompileErrorKind as K, Subject};
use crate::model::Rate;
use crate::sample::SampleTime;

/// Each block's rate and the distinct periodic discrete rates `(period, offset)`. The rate of a block of
/// the `k`-th triggered group is `Discrete(periodic.len() + k)`: triggered rates follow the periodic ones
/// and have no hit times (they hit when their trigger fires).
pub(super) type ResolvedRates = (Vec<Rate>, Vec<(f64, f64)>);

/// Resolves every block's sample time from its declaration and its neighbours'; `None` (with the errors
/// pushed) if a rate conflicts or cannot be resolved. `triggered[b]` is the ordinal of the triggered group
/// block `b` runs in: the blocks around it see it as continuous (its outputs hold between triggers).
/// A block with `varying[b]` (a conditional group's output) is continuous unless it has a rate of its own:
/// its value changes when its group is enabled or disabled, so it and what it feeds are never constant.
pub(super) fn resolve_rates(
    blocks: &[(String, Box<dyn Block>)],
    ifaces: &[Interface],
    layouts: &[Layout],
    res: &[Resolved],
    (triggered, varying): (&[Option<usize>], &[bool]),
    errs: &mut Vec<CompileError>,
) -> Option<ResolvedRates> {
    let n = blocks.len();
    let mut st: Vec<Option<SampleTime>> = ifaces
        .iter()
        .zip(triggered)
        .zip(varying)
        .map(|((f, t), &v)| {
            if t.is_some()
                || (v && matches!(f.sample_time, SampleTime::Inherited | SampleTime::Constant))
            {
                Some(SampleTime::Continuous)
            } else {
                (f.sample_time != SampleTime::Inherited).then_some(f.sample_time)
            }
        })
        .collect();
    let mut sources: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut sinks: Vec<Vec<usize>> = vec![Vec::new(); n];
    for r in res {
        sources[r.dst].push(r.src);
        sinks[r.src].push(r.dst);
    }
    let mut bad = vec![false; n];
    // Forward propagation from sources, then backward from destinations for what is left. When a feedback
    // loop stalls propagation, a block takes its time from the connected blocks already resolved.
    for backward in [false, true] {
        let mut partial = false;
        loop {
            let mut progress = false;
            for b in 0..n {
                if st[b].is_some() || bad[b] {
                    continue;
                }
                let from = if backward { &sinks[b] } else { &sources[b] };
                let known = from.iter().filter(|&&s| st[s].is_some()).count();
                if from.is_empty() || known == 0 || (!partial && known < from.len()) {
                    continue;
                }
                let list: Vec<SampleTime> = from.iter().filter_map(|&s| st[s]).collect();
                match combine(&list) {
                    Ok(s) => st[b] = Some(s),
                    Err(m) => {
                        errs.push(CompileError::new(
                            K::SampleTime,
                            Subject::Block(b),
                            format!("block `{}` inherits its sample time but {m}; give it an explicit `sample_time`", blocks[b].0),
                        ));
                        bad[b] = true;
                    }
                }
                progress = true;
                partial = false;
            }
            if !progress {
                if partial {
                    break;
                }
                partial = true;
            }
        }
    }
    let mut rates: Vec<(f64, f64)> = Vec::new();
    let mut out = Vec::with_capacity(n);
    for b in 0..n {
        let name = &blocks[b].0;
        let rate = match st[b] {
            None if bad[b] => Rate::Continuous,
            None => {
                errs.push(CompileError::new(
                    K::SampleTime,
                    Subject::Block(b),
                    format!("cannot resolve the inherited sample time of block `{name}`: nothing it is connected to has a sample time; give it an explicit `sample_time`"),
                ));
                Rate::Continuous
            }
            Some(SampleTime::Continuous) => Rate::Continuous,
            Some(SampleTime::Constant) => {
                if let Some(&s) = sources[b]
                    .iter()
                    .find(|&&s| !matches!(st[s], Some(SampleTime::Constant) | None))
                {
                    errs.push(CompileError::new(
                        K::SampleTime,
                        Subject::Block(b),
                        format!("block `{name}` has a constant sample time but its input comes from `{}`, which is not constant", blocks[s].0),
                    ));
                }
                Rate::Constant
            }
            Some(SampleTime::Discrete { period, offset }) => {
                let r = rates
                    .iter()
                    .position(|&(p, o)| p == period && o == offset)
                    .unwrap_or_else(|| {
                        rates.push((period, offset));
                        rates.len() - 1
                    });
                Rate::Discrete(r)
            }
            Some(SampleTime::Inherited | SampleTime::Triggered) => Rate::Continuous,
        };
        out.push(rate);
    }
    // The triggered groups' rates, after the periodic ones.
    for b in 0..n {
        if let Some(k) = triggered[b] {
            out[b] = Rate::Discrete(rates.len() + k);
        }
    }
    for (b, &rate) in out.iter().enumerate() {
        let name = &blocks[b].0;
        if layouts[b].n_discrete() > 0 && !matches!(rate, Rate::Discrete(_)) {
            errs.push(CompileError::new(
                K::SampleTime,
                Subject::Block(b),
                format!("block `{name}` has discrete states and needs a discrete sample time"),
            ));
        }
        if layouts[b].n_continuous() > 0 && rate != Rate::Continuous {
            errs.push(CompileError::new(
                K::SampleTime,
                Subject::Block(b),
                format!("block `{name}` has continuous states and needs a continuous sample time"),
            ));
        }
        if !layouts[b].zero_crossings.is_empty() && rate != Rate::Continuous {
            errs.push(CompileError::new(
                K::SampleTime,
                Subject::Block(b),
                format!(
                    "block `{name}` has zero-crossing functions and needs a continuous sample time"
                ),
            ));
        }
    }
    if errs.is_empty() {
        Some((out, rates))
    } else {
        None
    }
}

/// The fundamental sample time: the largest `base` of which every period and offset is a whole multiple
/// (within 1e-9 relative), like Simulink's fundamental step. `None` if the rates are not commensurate.
pub(super) fn base_tick(rates: &[(f64, f64)]) -> Option<f64> {
    let vals: Vec<f64> = rates
        .iter()
        .flat_map(|&(p, o)| [p, o])
        .filter(|v| *v > 0.0)
        .collect();
    let smallest = vals.iter().copied().fold(f64::INFINITY, f64::min);
    if !smallest.is_finite() {
        return None;
    }
    let tol = 1e-9 * smallest;
    let mut g = vals[0];
    for &v in &vals[1..] {
        let (mut a, mut b) = (g.max(v), g.min(v));
        while b > tol {
            let mut r = a - (a / b).floor() * b;
            if r > b - tol {
                r = 0.0;
            }
            a = b;
            b = r;
        }
        g = a;
    }
    // Snap to 1/N when that is what it is (0.001 rather than 0.0009999999999999998).
    let inv = (1.0 / g).round();
    if inv >= 1.0 && (1.0 / inv - g).abs() <= 1e-9 * g {
        g = 1.0 / inv;
    }
    // Incommensurate rates drive the remainder chain to a tiny spurious divisor: a real fundamental step is
    // not a millionth of the smallest period.
    if g < 1e-6 * smallest {
        return None;
    }
    let ok = vals.iter().all(|&v| {
        let k = (v / g).round();
        k <= 1e12 && (v - k * g).abs() <= 1e-9 * v
    });
    ok.then_some(g)
}

/// The sample time an inherited block takes from the blocks it is connected to.
pub(super) fn combine(list: &[SampleTime]) -> Result<SampleTime, String> {
    let live: Vec<SampleTime> = list
        .iter()
        .copied()
        .filter(|s| *s != SampleTime::Constant)
        .collect();
    if live.is_empty() {
        return Ok(SampleTime::Constant);
    }
    if live.contains(&SampleTime::Continuous) {
        return Ok(SampleTime::Continuous);
    }
    let mut fastest = live[0];
    for s in &live {
        if let (SampleTime::Discrete { period: p, .. }, SampleTime::Discrete { period: q, .. }) =
            (s, fastest)
            && *p < q
        {
            fastest = *s;
        }
    }
    let SampleTime::Discrete {
        period: pf,
        offset: of,
    } = fastest
    else {
        return Ok(SampleTime::Continuous);
    };
    for s in &live {
        if let SampleTime::Discrete { period, offset } = *s {
            let ratio = period / pf;
            let off = (offset - of) / pf;
            if (ratio - ratio.round()).abs() > 1e-9 || (off - off.round()).abs() > 1e-9 {
                return Err(format!(
                    "its inputs run at incompatible rates [{pf}, {of}] and [{period}, {offset}]"
                ));
            }
        }
    }
    Ok(fastest)
}
