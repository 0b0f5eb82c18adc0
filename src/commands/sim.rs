//! `sim validate REF.json` and `sim bench` (docs/sim-reference.md): read and
//! check a reference trace, run the simulator's checks against it, and time
//! the peer benchmark's manoeuvre; print text or one JSON document. Exit 0
//! pass, 1 a validation that ran and failed, 2 a bad trace or bad flags.

use crate::cli::GlobalArgs;
use crate::error;
use crate::sim::bench::{self, BenchReport};
use crate::sim::trace::Trace;
use crate::sim::validate::{self, ValidationReport};
use crate::sim::Physics;
use anyhow::Context;
use std::path::PathBuf;

/// The most drones and seconds `sim bench` accepts.
const MAX_BENCH_DRONES: usize = 1_000_000;
const MAX_BENCH_SECONDS: f64 = 3600.0;

#[derive(Debug, clap::Subcommand)]
pub enum SimCommand {
    /// Check the quadrotor model and controller against a gym-pybullet-drones
    /// reference trace: one-step transitions, controller replay, closed loop.
    Validate(ValidateArgs),
    /// Time the peer benchmark's manoeuvre (N drones ramp +1 m in x and z over
    /// 4 s, then hold; pyb physics at 240 Hz, DSL PID at 48 Hz).
    Bench(BenchArgs),
}

#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// A reference trace (format impedancegpt-sim-reference/1).
    #[arg(value_name = "REF.json")]
    pub trace: PathBuf,
}

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Number of drones.
    #[arg(long, default_value_t = 10)]
    pub drones: usize,
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Physics mode (the peer benchmark's is pyb).
    #[arg(long, value_enum, default_value = "pyb")]
    pub physics: PhysicsArg,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PhysicsArg {
    Pyb,
    Dyn,
}

pub fn run(cmd: SimCommand, global: &GlobalArgs) -> anyhow::Result<u8> {
    match cmd {
        SimCommand::Validate(args) => run_validate(args, global),
        SimCommand::Bench(args) => run_bench(args, global),
    }
}

fn run_validate(args: ValidateArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let shown = args.trace.display().to_string();
    let text = std::fs::read_to_string(&args.trace)
        .map_err(error::input)
        .with_context(|| format!("{shown}: cannot read"))?;
    let trace = Trace::from_json_str(&text)
        .map_err(error::input)
        .with_context(|| format!("{shown}: not a usable reference trace"))?;
    let report = validate::validate(&trace);
    if global.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_validation(&shown, &report);
    }
    Ok(if report.pass { 0 } else { 1 })
}

fn verdict(pass: bool) -> &'static str {
    if pass {
        "pass"
    } else {
        "FAIL"
    }
}

fn print_validation(shown: &str, r: &ValidationReport) {
    println!("{shown}: {} physics, {} entries", r.physics, r.entries);
    println!(
        "  one step     max position error {:.3e} m (tolerance {:.0e}), velocity {:.3e} m/s ({:.0e}) over {} transitions: {}",
        r.one_step_max_position_error_m,
        r.one_step_position_tolerance_m,
        r.one_step_max_velocity_error_mps,
        r.one_step_velocity_tolerance_mps,
        r.transitions,
        verdict(r.one_step_pass)
    );
    println!(
        "  controller   max command error {:.3e} RPM (tolerance {}): {}",
        r.controller_max_rpm_error,
        r.controller_tolerance_rpm,
        verdict(r.controller_pass)
    );
    println!(
        "  closed loop  RMS tracking error {:.4} m vs the trace's {:.4} m (within {}), largest distance from the trace {:.4} m (< {}): {}",
        r.closed_loop_rms_tracking_error_m,
        r.reference_rms_tracking_error_m,
        validate::RMS_TOLERANCE_M,
        r.closed_loop_max_position_diff_m,
        validate::MAX_DIFF_TOLERANCE_M,
        verdict(r.closed_loop_pass)
    );
    println!("{}", if r.pass { "PASS" } else { "FAIL" });
}

fn run_bench(args: BenchArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    if args.drones == 0 || args.drones > MAX_BENCH_DRONES {
        return Err(error::input(anyhow::anyhow!(
            "--drones: must be from 1 to {MAX_BENCH_DRONES}, found {}",
            args.drones
        )));
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= MAX_BENCH_SECONDS) {
        return Err(error::input(anyhow::anyhow!(
            "--seconds: must be above 0 and at most {MAX_BENCH_SECONDS}, found {}",
            args.seconds
        )));
    }
    let physics = match args.physics {
        PhysicsArg::Pyb => Physics::Pyb,
        PhysicsArg::Dyn => Physics::Dyn,
    };
    let report = bench::run(args.drones, args.seconds, physics);
    if global.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_bench(&report);
    }
    Ok(0)
}

fn print_bench(r: &BenchReport) {
    println!(
        "{} drones, {} s simulated ({} physics at {} Hz, DSL PID at {} Hz), {} threads",
        r.drones, r.seconds, r.physics, r.physics_hz, r.ctrl_hz, r.threads
    );
    println!(
        "  {:.0} drone physics steps/s, {:.0}x real time ({:.4} s wall), final error {:.4} m",
        r.drone_steps_per_s, r.real_time_factor, r.wall_s, r.final_error_m
    );
}
