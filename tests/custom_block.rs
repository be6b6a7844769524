//! The custom-block example (examples/custom_block.rs) as a test, so the documented example cannot rot.

#[allow(dead_code)]
#[path = "../examples/custom_block.rs"]
mod example;

#[test]
fn the_friction_block_works_alone_and_in_a_diagram() {
    // Alone: F = -(fc tanh(v/eps) + b v) = -(2 tanh(2e4) + 1.5 * 2) = -5 (tanh(2e4) is 1 to machine precision).
    assert!((example::check_alone() + 5.0).abs() < 1e-12);
    // In a diagram: the mass settles where the push balances the friction, 5 = fc + b v, so v = 2 m/s
    // (the mass and time constant m / b = 1.33 s give e^{-20/1.33} ≈ 3e-7 left after 20 s).
    assert!((example::run_diagram() - 2.0).abs() < 1e-5);
    // A duplicate registration is refused.
    let mut reg = glide::registry().unwrap();
    example::register(&mut reg).unwrap();
    assert!(example::register(&mut reg).is_err());
}
