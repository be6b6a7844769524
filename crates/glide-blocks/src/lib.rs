//! Glide's block library: sources, math, continuous, discrete and sink blocks, each with its documentation,
//! registered explicitly into a [`glide_core::Registry`] by [`register`].
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod actuators;
pub mod bus;
pub mod continuous;
pub mod discontinuities;
pub mod discrete;
pub mod fcn;
pub mod functions;
pub mod linear;
pub mod lookup;
pub mod lookup_nd;
pub mod math;
pub mod memory;
pub mod metrics;
pub mod pid;
pub mod plot;
pub mod routing;
pub mod sensors;
pub mod signals;
pub mod sinks;
pub mod sources;

use glide_core::{Block, BlockDoc, Check, ParamError, Params, Registry, RegistryError};

/// A block type of this library: its name, documentation and constructor from parameters.
type Entry = (
    &'static str,
    fn() -> BlockDoc,
    fn(&Params) -> Result<Box<dyn Block>, ParamError>,
);

fn entries() -> Vec<Entry> {
    vec![
        ("Constant", sources::constant_doc, sources::build_constant),
        ("Step", sources::step_doc, sources::build_step),
        ("Sine", sources::sine_doc, sources::build_sine),
        ("Ramp", signals::ramp_doc, signals::build_ramp),
        ("Pulse", signals::pulse_doc, signals::build_pulse),
        ("Clock", signals::clock_doc, signals::build_clock),
        ("Chirp", signals::chirp_doc, signals::build_chirp),
        (
            "RandomNumber",
            signals::random_number_doc,
            signals::build_random_number,
        ),
        (
            "BandLimitedWhiteNoise",
            signals::noise_doc,
            signals::build_noise,
        ),
        (
            "SignalFromCsv",
            signals::signal_from_csv_doc,
            signals::build_signal_from_csv,
        ),
        ("Gain", math::gain_doc, math::build_gain),
        ("Sum", math::sum_doc, math::build_sum),
        ("Product", math::product_doc, math::build_product),
        ("Divide", math::product_doc, math::build_divide),
        ("Abs", math::abs_doc, math::build_abs),
        ("Bias", functions::bias_doc, functions::build_bias),
        ("Sign", functions::sign_doc, functions::build_sign),
        (
            "Rounding",
            functions::rounding_doc,
            functions::build_rounding,
        ),
        ("Math", functions::math_doc, functions::build_math),
        (
            "Trigonometry",
            functions::trigonometry_doc,
            functions::build_trigonometry,
        ),
        (
            "RelationalOperator",
            functions::relational_doc,
            functions::build_relational,
        ),
        ("Logic", functions::logic_doc, functions::build_logic),
        ("Lookup1D", lookup::lookup_1d_doc, lookup::build_lookup_1d),
        ("Lookup2D", lookup::lookup_2d_doc, lookup::build_lookup_2d),
        (
            "LookupND",
            lookup_nd::lookup_nd_doc,
            lookup_nd::build_lookup_nd,
        ),
        (
            "RepeatingSequence",
            lookup::repeating_sequence_doc,
            lookup::build_repeating_sequence,
        ),
        (
            "CoulombViscousFriction",
            functions::friction_doc,
            functions::build_friction,
        ),
        ("Relay", memory::relay_doc, memory::build_relay),
        ("Memory", memory::memory_doc, memory::build_memory),
        ("Backlash", memory::backlash_doc, memory::build_backlash),
        (
            "HitCrossing",
            memory::hit_crossing_doc,
            memory::build_hit_crossing,
        ),
        ("Fcn", fcn::fcn_doc, fcn::build_fcn),
        ("MinMax", math::min_max_doc, math::build_min_max),
        (
            "Saturation",
            discontinuities::saturation_doc,
            discontinuities::build_saturation,
        ),
        (
            "DeadZone",
            discontinuities::dead_zone_doc,
            discontinuities::build_dead_zone,
        ),
        (
            "RateLimiter",
            discontinuities::rate_limiter_doc,
            discontinuities::build_rate_limiter,
        ),
        ("Mux", routing::mux_doc, routing::build_mux),
        ("Demux", routing::demux_doc, routing::build_demux),
        ("Selector", routing::selector_doc, routing::build_selector),
        ("Switch", routing::switch_doc, routing::build_switch),
        ("Merge", routing::merge_doc, routing::build_merge),
        (
            "RateTransition",
            discrete::rate_transition_doc,
            discrete::build_rate_transition,
        ),
        (
            "DataTypeConversion",
            functions::data_type_conversion_doc,
            functions::build_data_type_conversion,
        ),
        (
            "SignalGenerator",
            signals::signal_generator_doc,
            signals::build_signal_generator,
        ),
        ("BusCreator", bus::bus_creator_doc, bus::build_bus_creator),
        (
            "BusSelector",
            bus::bus_selector_doc,
            bus::build_bus_selector,
        ),
        (
            "Integrator",
            continuous::integrator_doc,
            continuous::build_integrator,
        ),
        (
            "Derivative",
            continuous::derivative_doc,
            continuous::build_derivative,
        ),
        ("PID", pid::pid_doc, pid::build_pid),
        ("DcMotorScrew", actuators::motor_doc, actuators::build_motor),
        (
            "DcMotorScrewInverse",
            actuators::motor_inverse_doc,
            actuators::build_motor_inverse,
        ),
        (
            "IdealActuator",
            actuators::ideal_actuator_doc,
            actuators::build_ideal_actuator,
        ),
        (
            "FirstOrderServo",
            actuators::servo_doc,
            actuators::build_servo,
        ),
        ("Encoder", sensors::encoder_doc, sensors::build_encoder),
        (
            "VelocityEstimator",
            sensors::velocity_doc,
            sensors::build_velocity,
        ),
        (
            "TrackingMetrics",
            metrics::tracking_doc,
            metrics::build_tracking,
        ),
        (
            "TransportDelay",
            continuous::transport_delay_doc,
            continuous::build_transport_delay,
        ),
        (
            "StateSpace",
            linear::state_space_doc,
            linear::build_state_space,
        ),
        (
            "TransferFunction",
            linear::transfer_function_doc,
            linear::build_transfer_function,
        ),
        (
            "FirstOrderLag",
            linear::first_order_lag_doc,
            linear::build_first_order_lag,
        ),
        (
            "DiscreteStateSpace",
            linear::discrete_state_space_doc,
            linear::build_discrete_state_space,
        ),
        (
            "DiscreteTransferFunction",
            linear::discrete_tf_doc,
            linear::build_discrete_tf,
        ),
        (
            "DiscreteFilter",
            linear::discrete_filter_doc,
            linear::build_discrete_filter,
        ),
        (
            "DiscreteIntegrator",
            discrete::discrete_integrator_doc,
            discrete::build_discrete_integrator,
        ),
        (
            "Quantizer",
            discrete::quantizer_doc,
            discrete::build_quantizer,
        ),
        (
            "UnitDelay",
            discrete::unit_delay_doc,
            discrete::build_unit_delay,
        ),
        ("ZeroOrderHold", discrete::zoh_doc, discrete::build_zoh),
        ("Scope", sinks::scope_doc, sinks::build_scope),
        ("Terminator", sinks::terminator_doc, sinks::build_terminator),
        ("XYGraph", sinks::xy_graph_doc, sinks::build_xy_graph),
        ("Plot3D", sinks::plot3d_doc, sinks::build_plot3d),
        ("ToFile", sinks::to_file_doc, sinks::build_to_file),
        ("Display", sinks::display_doc, sinks::build_display),
        ("Stop", sinks::stop_doc, sinks::build_stop),
        ("Assertion", sinks::assertion_doc, sinks::build_assertion),
    ]
}

/// Registers every block of the library.
pub fn register(reg: &mut Registry) -> Result<(), RegistryError> {
    for (name, doc, build) in entries() {
        reg.register(name, doc(), build)?;
    }
    Ok(())
}

/// Reads the common `sample_time` parameter.
pub(crate) fn sample_time(
    p: &Params,
    default: glide_core::SampleTime,
) -> Result<glide_core::SampleTime, ParamError> {
    p.sample_time_or("sample_time", default)
}

/// The documentation entry of the common `sample_time` parameter.
pub(crate) fn sample_time_doc(default: &'static str) -> glide_core::ParamDoc {
    glide_core::ParamDoc {
        name: "sample_time",
        kind: "number or [period, offset]",
        default,
        units: "s",
        meaning: "0 continuous, -1 inherited, inf constant, T or [T, offset] discrete",
        tunable: false,
        check: Check::Any,
    }
}

/// The interface of a one-input, one-output block of inherited width: input `u` (direct feedthrough as
/// given), output `y`.
pub(crate) fn siso(feedthrough: bool) -> glide_core::Interface {
    glide_core::Interface::new(
        vec![glide_core::PortDecl::input(
            "u",
            glide_core::Width::Inherited,
            feedthrough,
        )],
        vec![glide_core::PortDecl::output(
            "y",
            glide_core::Width::Inherited,
        )],
    )
}

/// Index of element `i` in a value of length `len` that is a scalar (broadcast) or one value per element.
#[inline]
pub(crate) fn bcast(len: usize, i: usize) -> usize {
    if len == 1 { 0 } else { i }
}

/// `y = s` as a kernel expression: `-0.0 + 1·s`, which is `s` bit for bit.
pub(crate) fn copy_of(
    k: &glide_core::kernel::KernelBuilder<'_>,
    s: glide_core::kernel::Src,
) -> glide_core::kernel::Affine {
    glide_core::kernel::Affine::sum(vec![(k.literal(1.0), s)])
}

/// Element `i` of a parameter given as a scalar (broadcast) or one value per element.
#[inline]
pub(crate) fn at(v: &[f64], i: usize) -> f64 {
    if v.len() == 1 { v[0] } else { v[i] }
}

/// Input ports `in1`, `in2`, ... of inherited width.
pub(crate) fn numbered_inputs(n: usize, feedthrough: bool) -> Vec<glide_core::PortDecl> {
    (0..n)
        .map(|i| {
            glide_core::PortDecl::input(
                &format!("in{}", i + 1),
                glide_core::Width::Inherited,
                feedthrough,
            )
        })
        .collect()
}

/// The common width of inputs `in1, in2, ...` under scalar expansion: the widest, with every other input of
/// that width or scalar.
pub(crate) fn expanded_width(w: &[usize]) -> Result<usize, String> {
    let n = w.iter().copied().max().unwrap_or(1);
    for (i, &wi) in w.iter().enumerate() {
        expand_width(&format!("input in{}", i + 1), wi, n)?;
    }
    Ok(n)
}

/// Broadcasts a scalar or checks a vector against width `n` (Simulink's scalar expansion).
pub(crate) fn expand_width(what: &str, len: usize, n: usize) -> Result<(), String> {
    if len == 1 || len == n {
        Ok(())
    } else {
        Err(format!(
            "{what} has {len} elements but the signal has width {n}; give 1 or {n}"
        ))
    }
}
