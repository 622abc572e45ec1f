//! `dancebot robots`: the shipped robot profiles with their measured proportions.
use anyhow::Context;
use clap::Args;
use dancebot_retarget::balance::ImuBoard;
use dancebot_retarget::shipped_robots;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot robots\n  dancebot robots --json\n  dancebot robots my_robot.toml --package-path ~/catkin_ws/src"
)]
pub struct RobotsArgs {
    /// Show only these (shipped names or profile paths); all shipped ones by default.
    robots: Vec<String>,
    #[command(flatten)]
    load: crate::args::RobotLoadArgs,
}

#[derive(serde::Serialize)]
struct Card {
    name: String,
    description: String,
    profile: String,
    urdf: String,
    bus: &'static str,
    baud: u32,
    supply_voltage_v: f64,
    dof: usize,
    servos: Vec<String>,
    speed_rad_s: f64,
    proportions: dancebot_retarget::Proportions,
    /// The IMU the stabilizer reads (none: the robot keeps both feet planted).
    imu: Option<dancebot_retarget::balance::ImuSpec>,
    /// The stabilizer's gains (the profile's `[balance]` over the derived defaults).
    balance: dancebot_retarget::balance::BalanceGains,
    /// How far ahead of the plan the arms and head are commanded (the servos' lag; ms).
    command_lead_ms: f64,
    /// Where that figure comes from: "profile" (measured) or "servo model" (a floor).
    command_lead_from: &'static str,
    /// The chains, by joint name: base, chest, spine, legs, arms, head.
    body: Body,
    /// What loaded but not as written (mesh files not found and what stands in for them).
    warnings: Vec<String>,
}

#[derive(serde::Serialize)]
struct Body {
    base: String,
    chest: String,
    spine: Vec<String>,
    legs: [Vec<String>; 2],
    arms: [Vec<String>; 2],
    head: Vec<String>,
    /// Per hand: its link, the tip in the link's frame (m) and where the tip comes from.
    hand_tips: [(String, [f64; 3], dancebot_retarget::TipFrom); 2],
    /// Both legs have an ankle roll (without one the feet stay planted).
    ankle_roll: bool,
}

impl Body {
    fn of(r: &dancebot_retarget::Robot) -> Body {
        let b = r.body();
        let names = |dofs: &[usize]| -> Vec<String> {
            dofs.iter().map(|&d| r.joints[d].name.clone()).collect()
        };
        Body {
            spine: names(&b.spine),
            legs: [names(&b.legs[0]), names(&b.legs[1])],
            arms: [names(&b.arms[0]), names(&b.arms[1])],
            head: names(&b.head),
            base: b.base,
            chest: b.chest,
            hand_tips: [0, 1].map(|s| {
                let (tip, from) = r.hand_tip(s);
                (r.hands[s].clone(), [tip.x, tip.y, tip.z], from)
            }),
            ankle_roll: r.legs_roll(),
        }
    }
}

pub fn run(a: RobotsArgs, json: bool) -> anyhow::Result<ExitCode> {
    let names: Vec<String> = if a.robots.is_empty() {
        shipped_robots().iter().map(|s| s.to_string()).collect()
    } else {
        a.robots
    };
    let mut cards = Vec::new();
    for n in &names {
        // The card prints the load warnings itself (in the JSON too), so not via load().
        let r = dancebot_retarget::Robot::load_with(n, &a.load.options())
            .with_context(|| format!("loading robot {n}"))?;
        let mut servos: Vec<String> = r.joints.iter().map(|j| j.servo.name.to_string()).collect();
        servos.sort();
        servos.dedup();
        let speed = (0..r.joints.len())
            .map(|i| r.no_load_speed_rad_s(i))
            .fold(f64::INFINITY, f64::min);
        cards.push(Card {
            name: r.name.clone(),
            description: r.description.clone(),
            profile: r.profile_path.display().to_string(),
            urdf: r.urdf_path.display().to_string(),
            bus: r.bus.as_str(),
            baud: r.baud,
            supply_voltage_v: r.supply_voltage_v,
            dof: r.joints.len(),
            servos,
            speed_rad_s: speed,
            proportions: r.proportions.clone(),
            imu: r.imu.clone(),
            balance: r.balance.clone(),
            command_lead_ms: r.command_lead.s * 1e3,
            command_lead_from: if r.command_lead.from_profile {
                "profile"
            } else {
                "servo model"
            },
            body: Body::of(&r),
            warnings: r.warnings.clone(),
        });
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&cards)?);
        return Ok(ExitCode::SUCCESS);
    }
    for c in &cards {
        let p = &c.proportions;
        println!("{}: {}", c.name, c.description);
        for w in &c.warnings {
            println!("  warning: {w}");
        }
        println!(
            "  {} DoF, {} on {} at {} baud, {} V (no-load {:.2} rad/s)",
            c.dof,
            c.servos.join(", "),
            c.bus,
            c.baud,
            c.supply_voltage_v,
            c.speed_rad_s
        );
        println!("  height {:.3} m, mass {:.3} kg", p.height_m, p.mass_kg);
        println!(
            "  leg {:.4} m (thigh {:.4}, shank {:.4}, ankle {:.4}), hip width {:.4} m",
            p.leg_length_m, p.thigh_m, p.shank_m, p.ankle_height_m, p.hip_width_m
        );
        println!(
            "  arm: upper {:.4} m, forearm {:.4} m, shoulder width {:.4} m, torso {:.4} m",
            p.upper_arm_m, p.forearm_m, p.shoulder_width_m, p.torso_height_m
        );
        let body = &c.body;
        let spine = if body.spine.is_empty() {
            format!("torso {} (no spine)", body.chest)
        } else {
            format!(
                "pelvis {}, spine {} ({} DoF), chest {}",
                body.base,
                body.spine.join(" → "),
                body.spine.len(),
                body.chest
            )
        };
        println!(
            "  body: {spine}; legs {}+{} DoF, arms {}+{} DoF, neck {} DoF",
            body.legs[0].len(),
            body.legs[1].len(),
            body.arms[0].len(),
            body.arms[1].len(),
            body.head.len()
        );
        for (side, (link, tip, from)) in ["left", "right"].iter().zip(&body.hand_tips) {
            use dancebot_retarget::TipFrom;
            let how = match from {
                TipFrom::LinkOrigin => continue,
                TipFrom::Profile => "the profile's tip",
                TipFrom::CollisionShape => "inferred: the far end of its collision shapes",
                TipFrom::Inertial => "inferred: twice its centre of mass (no collision shape)",
            };
            println!(
                "  {side} hand: {link} at [{:.3}, {:.3}, {:.3}] m ({how})",
                tip[0], tip[1], tip[2]
            );
        }
        if !body.ankle_roll {
            println!(
                "  legs without an ankle roll: both feet stay planted, the hips over the ankles"
            );
        }
        let b = &c.balance;
        match &c.imu {
            Some(imu) => println!(
                "  balance: IMU {} on {} ({:.0} ms old), {}; gyro {:.3} rad per rad/s, tilt {:.3}, COM height {:.3} m",
                match imu.board {
                    ImuBoard::OpenCr { id } => format!("OpenCR (id {id})"),
                    ImuBoard::Host => "read by the host".to_string(),
                },
                imu.link,
                imu.latency_s * 1000.0,
                if body.ankle_roll { "steps" } else { "feet planted" },
                b.gyro_gain,
                b.tilt_gain,
                b.com_height_m
            ),
            None => println!("  balance: no IMU in the profile, so both feet stay planted"),
        }
        println!(
            "  servo lag: arms, head and spine commanded {:.0} ms ahead ({}), legs on the plan's time",
            c.command_lead_ms,
            if c.command_lead_from == "profile" {
                "the profile's command_lead_ms"
            } else {
                "estimated from the servo model; measure it: dancebot check --check mujoco --measure-lag"
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}
