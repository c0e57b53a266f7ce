//! `planner robot check DIR`: load a robot description and report what it amounts to and what is
//! wrong with it (`planner::robot::check`); optionally write the suggested `collision_ignore`.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use planner::output_file::{check_writable, write_output};
use planner::robot::check::{check_robot, RobotReport};
use planner::robot::check_pairs::PairSettings;
use planner::robot::{description_file, load_robot, LoadOptions, LoadedRobot};
use planner::{errln, outln};

use super::Outcome;

#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Report mass, height, DoF, joints, surfaces (with the hull face under each), sensors, the
    /// half-sitting CoM and its support margin, and self-collision pairs; suggest a
    /// `collision_ignore` (MoveIt setup assistant's method, docs/howto-add-robot.md).
    ///
    /// Exit 0: no problem; 1: problems found (listed); 2: bad input.
    Check(CheckArgs),
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Robot directory (its `*.robot.json` and the URDF it names).
    dir: PathBuf,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Random configurations for the self-collision study (at least 1).
    #[arg(long, default_value_t = 1000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    samples: usize,
    /// Seed of the random configurations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the suggested `collision_ignore` (a JSON array of link pairs) to this file.
    #[arg(long, value_name = "FILE")]
    write_ignore: Option<PathBuf>,
}

pub fn run(command: &RobotCommand) -> Result<Outcome, planner::Error> {
    let RobotCommand::Check(args) = command;
    if let Some(out) = &args.write_ignore {
        check_writable(out)?;
    }
    let robot = load_robot(&description_file(&args.dir)?, &LoadOptions::default())?;
    let settings = PairSettings {
        samples: args.samples,
        seed: args.seed,
        ..PairSettings::default()
    };
    let report = check_robot(&robot, &settings)?;
    let ignore = report.pairs.collision_ignore();
    let ignore_json = serde_json::to_string_pretty(&ignore).expect("a list of strings") + "\n";
    if let Some(out) = &args.write_ignore {
        write_output(out, &ignore_json)?;
    }
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&report).expect("plain data")
        );
    } else {
        print_text(&robot, &report, args.write_ignore.as_deref(), &ignore_json);
    }
    Ok(if report.problems.is_empty() {
        Outcome::Feasible
    } else {
        Outcome::Infeasible
    })
}

/// Prints, for a robot about to be planned for, the collision meshes that could not be read and
/// the bodies left without collision shape, with a prominent count: their collisions are not
/// checked. Bodies whose URDF declares no collision element get one note line (not when `quiet`).
pub fn warn_collision_gaps(command: &str, robot: &LoadedRobot, quiet: bool) {
    let gaps = planner::robot::check_gaps::bodies_without_collision(&robot.model);
    let source = robot.model.source().display();
    let meshes: Vec<_> = robot
        .warnings
        .iter()
        .filter(|w| w.mesh_error.is_some())
        .collect();
    let (errors, notes): (Vec<_>, Vec<_>) = gaps.iter().partition(|g| g.is_error());
    for w in &meshes {
        errln!("{command}: warning: {source}: {w}");
    }
    for g in &errors {
        errln!("{command}: warning: {source}: {g}");
    }
    if !meshes.is_empty() || !errors.is_empty() {
        errln!(
            "{command}: WARNING: {} collision mesh(es) not read, {} bod{} with mass or a contact surface left without collision shape: \
             their collisions are NOT checked (see `planner robot check`)",
            meshes.len(),
            errors.len(),
            if errors.len() == 1 { "y" } else { "ies" }
        );
    }
    if !notes.is_empty() && !quiet {
        let names: Vec<&str> = notes.iter().map(|g| g.body.as_str()).collect();
        errln!(
            "{command}: note: {} bod{} with mass declare no collision shape in the URDF (not collision-checked): {}",
            notes.len(),
            if notes.len() == 1 { "y" } else { "ies" },
            names.join(", ")
        );
    }
}

fn print_text(robot: &LoadedRobot, r: &RobotReport, written: Option<&Path>, ignore_json: &str) {
    let opt = |v: Option<f64>| v.map_or("—".to_owned(), |v| format!("{v:.3}"));
    let xyz = |p: &[f64; 3]| format!("({:+.3}, {:+.3}, {:+.3})", p[0], p[1], p[2]);
    outln!("robot `{}` ({})", r.robot, r.urdf);
    outln!(
        "mass {:.3} kg; height {:.3} m (all joints at 0), {:.3} m at half-sitting; {} DoF",
        r.mass_kg,
        r.height_zero_m,
        r.height_half_sitting_m,
        r.dof
    );
    outln!("joints (rad or m; velocity rad/s; effort N·m):");
    outln!(
        "  {:<24} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "name",
        "lower",
        "upper",
        "velocity",
        "effort",
        "half-sit"
    );
    for j in &r.joints {
        outln!(
            "  {:<24} {:>9} {:>9} {:>9} {:>9} {:>+9.3}",
            j.name,
            opt(j.lower),
            opt(j.upper),
            opt(j.velocity),
            opt(j.effort),
            j.half_sitting
        );
    }
    outln!("surfaces at half-sitting (world, soles at z = 0):");
    for s in &r.surfaces {
        outln!(
            "  {:<16} on {:<20} {:.3} × {:.3} m at {} z axis {}{}",
            s.name,
            s.link,
            2.0 * s.half_extents_m[0],
            2.0 * s.half_extents_m[1],
            xyz(&s.position_world_m),
            xyz(&s.z_axis_world),
            if s.is_sole { "  SOLE" } else { "" }
        );
        match &s.hull_face {
            Some(f) => outln!(
                "    hull face under it: {:.3} × {:.3} m, centre {} in the surface frame; \
                 pose_link_surface.xyz_m on the face: {}",
                2.0 * f.half_extents_m[0],
                2.0 * f.half_extents_m[1],
                xyz(&f.centre_surface_m),
                xyz(&f.centre_link_m)
            ),
            None => outln!("    no collision hull on its link"),
        }
        for p in &s.protrusions {
            outln!(
                "    PROTRUDING: `{}` reaches {:.1} mm beyond the surface over its patch",
                p.link,
                p.depth_m * 1e3
            );
        }
    }
    outln!("force sensors (frame positions at half-sitting):");
    for s in &r.force_sensors {
        let above = s
            .height_above_sole_m
            .map(|h| format!(", {h:.3} m above its sole"))
            .unwrap_or_default();
        outln!(
            "  {:<24} on {:<20} frame {:<16} at {}{above}",
            s.name,
            s.link,
            s.frame,
            xyz(&s.position_world_m)
        );
    }
    let margin = r.support_margin_m.map_or("— (no soles)".to_owned(), |m| {
        format!("{:+.1} mm", m * 1e3)
    });
    outln!(
        "half-sitting CoM {} m; support margin {margin} (soles: {})",
        xyz(&r.com_half_sitting_world_m),
        r.soles.join(", ")
    );
    print_pairs(r);
    for g in r.shape_gaps.iter().filter(|g| !g.is_error()) {
        outln!("note: {g}: not collision-checked");
    }
    for n in &r.notes {
        outln!("note: {n}");
    }
    match written {
        Some(path) => outln!("suggested collision_ignore written to {}", path.display()),
        None => outln!("suggested collision_ignore:\n{}", ignore_json.trim_end()),
    }
    if r.problems.is_empty() {
        outln!("OK: no problem found in {}", robot.model.source().display());
    } else {
        outln!("{} PROBLEM(S):", r.problems.len());
        for p in &r.problems {
            outln!("  - {p}");
        }
    }
}

fn print_pairs(r: &RobotReport) {
    let p = &r.pairs;
    let pair = |l: &[String; 2]| format!("{} – {}", l[0], l[1]);
    outln!(
        "self-collision: {} link pairs in non-adjacent bodies; {} random configurations within the limits (seed {})",
        p.link_pairs, p.samples, p.seed
    );
    let skipped = p.adjacent.iter().filter(|a| a.skipped_by_planner).count();
    outln!(
        "  adjacent: {} pairs ({skipped} parent–child bodies, skipped by the planner anyway)",
        p.adjacent.len()
    );
    for a in p.adjacent.iter().filter(|a| !a.through.is_empty()) {
        outln!(
            "    {} through {} (no collision shape of their own)",
            pair(&a.links),
            a.through.join(", ")
        );
    }
    for c in &p.colliding_at_half_sitting {
        outln!(
            "  colliding at half-sitting: {} by {:.1} mm{}",
            pair(&c.links),
            -c.distance_m * 1e3,
            if c.ignored_by_description {
                " (ignored by the description)"
            } else {
                " (CHECKED by the description)"
            }
        );
    }
    for s in &p.suggestions {
        outln!("  suggest ignoring {}: {}", pair(&s.links), s.reason);
    }
    outln!(
        "  kept checked: {} pairs collided in some samples (below {:.0} %), {} never collided (MoveIt would ignore those; we keep them)",
        p.sometimes_colliding.len(), p.always_fraction * 100.0, p.never_colliding
    );
}
