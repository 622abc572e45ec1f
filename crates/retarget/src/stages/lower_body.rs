//! Lower body: base pose from the human pelvis (scaled), the centre of mass moved over the
//! support polygon by shifting the base, legs solved so planted soles stay flat and fixed.
//! Where a frame is infeasible (reach, balance, ZMP, speed, acceleration, leg collisions)
//! the lower-body amplitude is reduced around it and the pass repeats; a step that still
//! cannot be made is cancelled (the foot stays planted).

use super::contact_plan::ContactPlan;
use super::{Clip, HEADROOM};
use crate::check::zmp_margins;
use crate::filter::{dip, ratio_at, smooth_alpha};
use crate::geometry::{convex_hull, project_inside, signed_distance};
use crate::ik;
use crate::options::RetargetOptions;
use crate::plan::{self, FootPose, Plan, StepKnobs, Swing};
use crate::preview::PreviewControl;
use crate::report::LowerBodyLimits;
use crate::setup::Setup;
use nalgebra::{
    Isometry3, Point2, Point3, Rotation2, Translation3, UnitQuaternion, Vector2, Vector3,
};

/// Preview horizon of the COM planner (the OP3 online walking module's 1.6 s).
const PREVIEW_S: f64 = 1.6;

/// How far a swinging foot may miss its planned pose (it is flat again on landing, where
/// the planted-foot tolerance applies).
const SWING_POS_TOL_M: f64 = 0.005;
const SWING_ROT_TOL_RAD: f64 = 0.12;

/// The lower body's solve.
pub(crate) struct LowerBody {
    /// Joint angles per frame (leg joints solved, the others from the upper body).
    pub legs_q: Vec<Vec<f64>>,
    /// Base pose per frame.
    pub bases: Vec<Isometry3<f64>>,
    /// The contact plan of the last pass.
    pub plan: Plan,
    /// Worse leg's IK residual per frame.
    pub leg_res: Vec<ik::Residual>,
    /// Infeasible frames of the first full pass, by reason.
    pub first_reasons: LowerBodyLimits,
    /// The legs of the first full pass (no reduction yet): the reachable target.
    pub legs_reach: Vec<Vec<f64>>,
    /// Passes run.
    pub passes: usize,
    /// Lower-body amplitude factor per frame.
    pub alpha: Vec<f64>,
    /// The steps kept.
    pub swings: Vec<Swing>,
}

/// Base pose targets of one pass.
struct BaseTargets {
    rots: Vec<UnitQuaternion<f64>>,
    polys: Vec<Vec<Point2<f64>>>,
    /// Where the COM must stay: the support polygon, except in single support of a
    /// dynamic step, where it swings between the feet (both feet's hull) and the
    /// zero-moment point is what has to stay on the stance foot.
    com_polys: Vec<Vec<Point2<f64>>>,
    xys: Vec<Vector2<f64>>,
    zs: Vec<f64>,
}

/// Per frame: base rotation, support polygon, COM target.
struct ComTargets {
    rots: Vec<UnitQuaternion<f64>>,
    polys: Vec<Vec<Point2<f64>>>,
    com_polys: Vec<Vec<Point2<f64>>>,
    targets: Vec<Point2<f64>>,
}

/// What one pass found.
struct PassResult {
    bad: Vec<bool>,
    reasons: LowerBodyLimits,
    /// Per frame, base minus COM (ground plane).
    actual: Vec<Vector2<f64>>,
    coms: Vec<Point3<f64>>,
}

/// The solve's state across passes.
struct Passes {
    legs_q: Vec<Vec<f64>>,
    bases: Vec<Isometry3<f64>>,
    leg_res: Vec<ik::Residual>,
    offsets: Vec<Vector2<f64>>,
}

pub(crate) fn solve(
    setup: &Setup,
    clip: &Clip,
    opts: &RetargetOptions,
    contacts: &ContactPlan,
    out: &[Vec<f64>],
) -> LowerBody {
    let n = clip.n;
    let win = clip.frames(0.3).max(2);
    let mut swings = contacts.swings.clone();
    let mut req_lower = clip.ramp.clone();
    let mut alpha = smooth_alpha(&req_lower, win);
    let mut state = Passes {
        legs_q: vec![setup.stance.q_nominal.clone(); n],
        bases: vec![Isometry3::identity(); n],
        leg_res: vec![ik::Residual::default(); n],
        offsets: vec![Vector2::zeros(); n],
    };
    let mut plan_out = None;
    let mut first_reasons = LowerBodyLimits::default();
    let mut legs_reach = state.legs_q.clone();
    let mut passes = 0;
    for iter in 0..24 {
        let foot_plan = build_plan(setup, clip, contacts, &swings, &alpha);
        let targets = base_targets(
            setup,
            clip,
            opts,
            contacts,
            &foot_plan,
            &alpha,
            &state.offsets,
        );
        let mut result = solve_pass(setup, opts, &foot_plan, &targets, out, &mut state);

        // Dynamic balance: the COM's acceleration moves the zero-moment point; where it
        // leaves the (planned) support polygon the amplitude comes down there.
        for (t, zmp) in zmp_margins(&result.coms, &targets.polys, clip.fps)
            .iter()
            .enumerate()
        {
            if *zmp < opts.zmp_margin_m {
                result.bad[t] = true;
                result.reasons.zmp += 1;
            }
        }
        // The COM sits `offset` from the base; follow its slow part next pass.
        state.offsets = smooth_vec2(&result.actual, (0.06 * clip.fps).max(0.5));
        check_leg_speeds(setup, &state.legs_q, &mut result);
        plan_out = Some(foot_plan);
        if iter == 1 {
            first_reasons = result.reasons;
            legs_reach = state.legs_q.clone();
        }
        passes = iter + 1;
        if !result.bad.iter().any(|&is_bad| is_bad) && iter >= 1 {
            break;
        }
        if iter == 0 {
            // The first pass only measures where the COM sits relative to the base.
            continue;
        }
        reduce(
            &mut req_lower,
            &mut swings,
            &alpha,
            &result.bad,
            iter,
            contacts,
            win,
        );
        alpha = smooth_alpha(&req_lower, win);
    }
    LowerBody {
        legs_q: state.legs_q,
        bases: state.bases,
        plan: plan_out.expect("at least one pass ran"),
        leg_res: state.leg_res,
        first_reasons,
        legs_reach,
        passes,
        alpha,
        swings,
    }
}

fn build_plan(
    setup: &Setup,
    clip: &Clip,
    contacts: &ContactPlan,
    swings: &[Swing],
    alpha: &[f64],
) -> Plan {
    let measures = &clip.measures;
    plan::build(
        &clip.human,
        swings,
        &StepKnobs {
            nominal: setup.stance.nominal_feet,
            leg_scale: clip.leg_scale,
            robot_leg: setup.robot.proportions.leg_length_m,
            human_hip_width: measures.hip_width,
            human_ankle_height: measures.ankle_height,
            human_ground: measures.ground_z,
            has_yaw: setup.has_yaw,
            alpha,
            smooth_sigma_frames: (0.06 * clip.fps).max(1.0),
            lead: contacts.knobs.lead,
            lag: contacts.knobs.lag,
            dwell: contacts.knobs.dwell,
            dt: 1.0 / clip.fps,
            leg_accel: (0..setup.robot.joints.len())
                .filter(|&d| setup.is_leg_dof(d))
                .map(|d| setup.amax[d])
                .fold(f64::INFINITY, f64::min),
        },
    )
}

/// Base orientation, support polygon and base position targets for every frame first,
/// so base height can be smoothed over the clip.
fn base_targets(
    setup: &Setup,
    clip: &Clip,
    opts: &RetargetOptions,
    contacts: &ContactPlan,
    foot_plan: &Plan,
    alpha: &[f64],
    offsets: &[Vector2<f64>],
) -> BaseTargets {
    let ComTargets {
        rots,
        polys,
        com_polys,
        targets,
    } = com_targets(setup, clip, opts, contacts, foot_plan, alpha);
    let n = clip.n;
    let leg_len = setup.robot.proportions.leg_length_m;
    let mut xys = Vec::with_capacity(n);
    let mut zs = Vec::with_capacity(n);
    for t in 0..n {
        let alpha_t = alpha[t];
        let rot = rots[t];
        let drop =
            (clip.measures.stand_pelvis_height - contacts.pelvis_h[t]).max(0.0) * clip.leg_scale;
        let mut z =
            (setup.stance.z_nominal - alpha_t * drop).max(setup.stance.z_straight - 0.35 * leg_len);
        let mut xy = targets[t].coords + offsets[t];
        if !setup.has_roll {
            // Legs without a roll joint keep their feet flat only upright in the frontal
            // plane: the hips stay over the ankles sideways (the base neither sways
            // sideways nor rolls; the feet stay planted, see `steps_for`).
            let over_ankles = (0..2)
                .map(|s| {
                    let foot = setup.foot_link_pose(s, &foot_plan.feet[t][s]);
                    let ankle = foot * setup.ankle_in_foot[s];
                    ankle.y - (rot * setup.hip0[s]).y
                })
                .sum::<f64>()
                / 2.0;
            xy.y = over_ankles;
        }
        // Keep both legs within reach: cap the base height over each foot's ankle.
        for s in 0..2 {
            let foot = setup.foot_link_pose(s, &foot_plan.feet[t][s]);
            let ankle = foot * setup.ankle_in_foot[s];
            let hip = rot * setup.hip0[s];
            let dist = Vector2::new(xy.x + hip.x - ankle.x, xy.y + hip.y - ankle.y).norm();
            z = z.min(ankle.z - hip.z + (setup.reach[s].powi(2) - dist * dist).max(0.0).sqrt());
        }
        xys.push(xy);
        zs.push(z);
    }
    // Erode then smooth: the result never exceeds any frame's cap (the erosion reaches
    // 3 σ), and is smooth.
    let zs = plan::smooth(
        &plan::sliding_min(&zs, clip.frames(3.0 * BASE_HEIGHT_SIGMA_S).max(1)),
        (BASE_HEIGHT_SIGMA_S * clip.fps).max(0.5),
    );
    BaseTargets {
        rots,
        polys,
        com_polys,
        xys,
        zs,
    }
}

/// Per frame: base rotation, support polygon, and the COM target (support centre plus
/// the human's scaled, low-passed sway, kept inside the polygon).
fn com_targets(
    setup: &Setup,
    clip: &Clip,
    opts: &RetargetOptions,
    contacts: &ContactPlan,
    foot_plan: &Plan,
    alpha: &[f64],
) -> ComTargets {
    let (human, n, fps) = (&clip.human, clip.n, clip.fps);
    let mut rots = Vec::with_capacity(n);
    let mut polys = Vec::with_capacity(n);
    let mut targets = Vec::with_capacity(n);
    // The human's sway, low-passed below the robot's own sway resonance: a servo-held
    // robot is compliant (MuJoCo with the identified gains lags the plan by ~0.1 s
    // and overshoots it), so faster sway only rocks it off its feet.
    let mut sway_x = Vec::with_capacity(n);
    let mut sway_y = Vec::with_capacity(n);
    for t in 0..n {
        let sway_h = Rotation2::new(-contacts.psi_h[t])
            * (human[t].pelvis.xy() - foot_plan.human_support[t]);
        let mut sway = Rotation2::new(foot_plan.heading[t]) * sway_h * clip.leg_scale;
        let cap = 0.5 * setup.robot.proportions.leg_length_m;
        if sway.norm() > cap {
            sway *= cap / sway.norm();
        }
        let sway = sway * (opts.sway_gain * alpha[t] * foot_plan.sway_weight[t]);
        sway_x.push(sway.x);
        sway_y.push(sway.y);
    }
    let sigma = (opts.sway_smoothing_s * fps).max(0.5);
    let (sway_x, sway_y) = (plan::smooth(&sway_x, sigma), plan::smooth(&sway_y, sigma));
    for t in 0..n {
        let alpha_t = alpha[t];
        let rot = base_rotation(
            &human[t].torso,
            contacts.psi_h[t],
            foot_plan.heading[t],
            alpha_t,
            setup.has_yaw,
            setup.has_roll,
        );
        let poly = support_polygon(setup, &foot_plan.feet[t], foot_plan.stance[t]);
        let sway = Vector2::new(sway_x[t], sway_y[t]);
        // The target keeps well inside the feet (`sway_margin_m`), the hard COM margin
        // is what the check enforces.
        let margin = opts.sway_margin_m.max(opts.com_margin_m + 0.003);
        let com_target = project_inside(&poly, &(foot_plan.support[t] + sway), margin);
        rots.push(rot);
        polys.push(poly);
        targets.push(com_target);
    }
    // Projection leaves kinks where the target slides along the margin: smooth them out
    // (a short window), then put the target back inside the hard margin. Only the part
    // off the support centre is smoothed: the support centre crosses from foot to foot
    // exactly within each double support, and a blurred crossing would still be on its
    // way when the foot lifts, leaving the zero-moment point on the stance foot's edge.
    let target_x = plan::smooth(
        &(0..n)
            .map(|t| targets[t].x - foot_plan.support[t].x)
            .collect::<Vec<_>>(),
        sigma / 2.0,
    );
    let target_y = plan::smooth(
        &(0..n)
            .map(|t| targets[t].y - foot_plan.support[t].y)
            .collect::<Vec<_>>(),
        sigma / 2.0,
    );
    let (target_x, target_y): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|t| {
            (
                foot_plan.support[t].x + target_x[t],
                foot_plan.support[t].y + target_y[t],
            )
        })
        .unzip();
    // That path is the ZMP reference: the COM comes from it by preview control, so it
    // starts each weight shift before the reference does and the cart-table ZMP follows
    // the reference inside the feet (the COM's own path is smoother than the ZMP's).
    let preview = PreviewControl::new(
        1.0 / fps,
        setup.robot.balance.com_height_m,
        PREVIEW_S,
        1.0,
        1e-6,
    );
    let zmp_ref: Vec<Point2<f64>> = (0..n)
        .map(|t| {
            project_inside(
                &polys[t],
                &Point2::new(target_x[t], target_y[t]),
                opts.com_margin_m + 0.003,
            )
        })
        .collect();
    let (com_x, _) = preview.plan(&zmp_ref.iter().map(|p| p.x).collect::<Vec<_>>());
    let (com_y, _) = preview.plan(&zmp_ref.iter().map(|p| p.y).collect::<Vec<_>>());
    let com_polys: Vec<Vec<Point2<f64>>> = (0..n)
        .map(|t| {
            let single = !(foot_plan.stance[t][0] && foot_plan.stance[t][1]);
            if opts.dynamic_steps && single {
                support_polygon(setup, &foot_plan.feet[t], [true, true])
            } else {
                polys[t].clone()
            }
        })
        .collect();
    for t in 0..n {
        targets[t] = project_inside(
            &com_polys[t],
            &Point2::new(com_x[t], com_y[t]),
            opts.com_margin_m + 0.003,
        );
    }
    ComTargets {
        rots,
        polys,
        com_polys,
        targets,
    }
}

/// Solves the legs for every frame of one pass (into `state`) and marks the frames that are
/// out of reach, off balance or in leg collision.
fn solve_pass(
    setup: &Setup,
    opts: &RetargetOptions,
    foot_plan: &Plan,
    targets: &BaseTargets,
    out: &[Vec<f64>],
    state: &mut Passes,
) -> PassResult {
    let robot = setup.robot;
    let n = out.len();
    let joint_count = robot.joints.len();
    let mut q = out[0].clone();
    for (i, nominal) in setup.stance.q_nominal.iter().enumerate() {
        if setup.is_leg_dof(i) {
            q[i] = *nominal;
        }
    }
    let mut result = PassResult {
        bad: vec![false; n],
        reasons: LowerBodyLimits::default(),
        actual: vec![Vector2::zeros(); n],
        coms: Vec::with_capacity(n),
    };
    for t in 0..n {
        for i in 0..joint_count {
            if !setup.is_leg_dof(i) {
                q[i] = out[t][i];
            }
        }
        let base = Isometry3::from_parts(
            Translation3::new(targets.xys[t].x, targets.xys[t].y, targets.zs[t]),
            targets.rots[t],
        );
        let mut res = [ik::Residual::default(); 2];
        for s in 0..2 {
            res[s] = setup.solve_leg(
                s,
                &base,
                &foot_plan.feet[t][s],
                &mut q,
                if t == 0 { 80 } else { 20 },
            );
        }
        let poses = robot.model.fk(&base, &q);
        let com = robot.model.com(&poses);
        result.actual[t] = base.translation.vector.xy() - com.xy().coords;
        result.coms.push(com);
        let margin = signed_distance(&targets.com_polys[t], &com.xy());
        state.leg_res[t] = ik::Residual {
            pos_m: res[0].pos_m.max(res[1].pos_m),
            rot_rad: res[0].rot_rad.max(res[1].rot_rad),
        };
        // A planted foot must sit exactly (1 mm, 0.02 rad); a swinging one clears the floor
        // and only has to be flat again when it lands, so in the air it may miss by more.
        let swing_tol = |side: usize| !foot_plan.stance[t][side];
        let over = |side: usize| {
            let (pos, rot) = if swing_tol(side) {
                (SWING_POS_TOL_M, SWING_ROT_TOL_RAD)
            } else {
                (1e-3, 0.02)
            };
            res[side].pos_m > pos || res[side].rot_rad > rot
        };
        if over(0) || over(1) {
            result.bad[t] = true;
            result.reasons.reach += 1;
        }
        if margin < opts.com_margin_m - 5e-4 {
            result.bad[t] = true;
            result.reasons.balance += 1;
        }
        let collisions = leg_collisions(setup, &poses, opts.min_link_distance_m);
        if collisions > 0 {
            result.bad[t] = true;
            result.reasons.leg_collision += collisions;
        }
        state.legs_q[t].copy_from_slice(&q);
        state.bases[t] = base;
    }
    result
}

/// Capsule pairs closer than `min_distance` of a leg against the other leg or the
/// torso/head (arms move out of the way later, so arm pairs are theirs to fix).
fn leg_collisions(setup: &Setup, poses: &[Isometry3<f64>], min_distance: f64) -> usize {
    let Some(collider) = &setup.collider else {
        return 0;
    };
    let at = collider.at(poses);
    let arm = |link: usize| setup.arm_links[0][link] || setup.arm_links[1][link];
    let mut count = 0;
    for &(i, j) in &collider.pairs {
        let (link_i, link_j) = (collider.caps[i].link, collider.caps[j].link);
        if (setup.leg_links[link_i] || setup.leg_links[link_j])
            && !arm(link_i)
            && !arm(link_j)
            && at.distance_below(i, j, min_distance).is_some()
        {
            count += 1;
        }
    }
    for &(i, j) in &collider.close_pairs {
        let (link_i, link_j) = (collider.caps[i].link, collider.caps[j].link);
        if (setup.leg_links[link_i] || setup.leg_links[link_j])
            && !arm(link_i)
            && !arm(link_j)
            && at.distance_below(i, j, 0.0).is_some()
        {
            count += 1;
        }
    }
    count
}

/// Marks frames (and the frame before) where a leg joint's speed or acceleration is over
/// the headroom.
fn check_leg_speeds(setup: &Setup, legs_q: &[Vec<f64>], result: &mut PassResult) {
    let bounds = setup.bounds();
    let leg_dofs: Vec<usize> = setup.legs()[0]
        .dofs
        .iter()
        .chain(&setup.legs()[1].dofs)
        .copied()
        .collect();
    for t in 0..legs_q.len() {
        if ratio_at(legs_q, &leg_dofs, &bounds, t) > HEADROOM {
            result.bad[t] = true;
            result.bad[t.saturating_sub(1)] = true;
            result.reasons.speed_accel += 1;
        }
    }
}

/// Lowers the requested lower-body amplitude around every bad frame and cancels the
/// steps that cannot be made. Late passes go straight to the nominal pose and drop nearby
/// steps, so the loop always ends feasible.
fn reduce(
    req_lower: &mut [f64],
    swings: &mut Vec<Swing>,
    alpha: &[f64],
    bad: &[bool],
    iter: usize,
    contacts: &ContactPlan,
    win: usize,
) {
    let knobs = &contacts.knobs;
    let mut cancel = Vec::new();
    for t in (0..bad.len()).filter(|&t| bad[t]) {
        if alpha[t] < 0.05 {
            if let Some(k) = swings
                .iter()
                .position(|swing| t + knobs.lead >= swing.start && t <= swing.end + knobs.lag)
            {
                cancel.push(k);
            }
        }
        let late = iter >= 6;
        let to = if late { 0.0 } else { alpha[t] * 0.55 };
        if late {
            // Only the nearest step within reach is the problem: cancelling every step
            // near a bad frame threw away most of a stepping dance for a few frames.
            let reach = knobs.lead + win;
            let distance = |swing: &Swing| {
                if t < swing.start {
                    swing.start - t
                } else {
                    t.saturating_sub(swing.end)
                }
            };
            let nearest = swings
                .iter()
                .enumerate()
                .filter(|(_, swing)| t + reach >= swing.start && t <= swing.end + reach)
                .min_by_key(|(_, swing)| distance(swing))
                .map(|(k, _)| k);
            let hit = nearest.is_some();
            cancel.extend(nearest);
            // Far from any step, the stance itself (where the last step put the foot)
            // is the problem: undo that step.
            if !hit {
                if let Some(k) = swings.iter().rposition(|swing| swing.end < t) {
                    cancel.push(k);
                }
            }
        }
        dip(
            req_lower,
            t,
            if to < 0.05 { 0.0 } else { to },
            if late { 2 * win } else { win },
        );
    }
    cancel.sort();
    cancel.dedup();
    for k in cancel.into_iter().rev() {
        swings.remove(k);
    }
}

/// Support polygon of the planned stance feet.
fn support_polygon(setup: &Setup, feet: &[FootPose; 2], stance: [bool; 2]) -> Vec<Point2<f64>> {
    let mut pts = Vec::with_capacity(8);
    for s in 0..2 {
        if !stance[s] {
            continue;
        }
        let sole = &setup.robot.chains.feet[s];
        let rot = Rotation2::new(feet[s].yaw);
        for (along, across) in [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)] {
            pts.push(
                feet[s].xy + rot * Vector2::new(along * sole.half_length, across * sole.half_width),
            );
        }
    }
    convex_hull(&pts)
}

fn rz(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

/// Robot base orientation: the human torso relative to the human's feet heading, scaled
/// by `alpha`, tilt clamped, placed on the robot's feet heading.
/// Low-pass on the base height (Gaussian σ, s). The height follows the dancer's pelvis
/// and is capped by the legs' reach; at σ = 0.05 s the cap's corners came through as knee
/// and hip pitch accelerations of 1.0–1.7× the servo's around steps, which no amplitude
/// dip removed, so sts18 cancelled 33 of the shared clips' 200 copyable steps (0.1 s: 3).
const BASE_HEIGHT_SIGMA_S: f64 = 0.1;

/// The base tilts at most this far from upright (rad).
const MAX_TILT_RAD: f64 = 0.2;
/// The base turns at most this far from the feet's heading (rad).
const MAX_YAW_RAD: f64 = 0.4;

/// `x` limited to ±`limit` with continuous first and second derivatives: unchanged up to
/// half the limit, then a tanh knee. A hard clamp put a kink into the base's turn where
/// the dancer turned further, and the legs' joints took it as a one-frame acceleration of
/// 1.5–2.9× the servo's (sts18's hip yaw on jesse_dance).
pub(crate) fn soft_clamp(x: f64, limit: f64) -> f64 {
    let knee = 0.5 * limit;
    let over = x.abs() - knee;
    if over <= 0.0 {
        x
    } else {
        x.signum() * (knee + (limit - knee) * (over / (limit - knee)).tanh())
    }
}

fn base_rotation(
    torso: &UnitQuaternion<f64>,
    psi_h: f64,
    psi_r: f64,
    alpha: f64,
    has_yaw: bool,
    has_roll: bool,
) -> UnitQuaternion<f64> {
    let rel = rz(-psi_h) * torso;
    let up = rel * Vector3::z();
    let tilt = UnitQuaternion::rotation_between(&Vector3::z(), &up).unwrap_or_default();
    let yaw_part = tilt.inverse() * rel;
    let yaw = yaw_part.scaled_axis().z;
    let mut tilt_axis = tilt.scaled_axis() * alpha;
    if !has_roll {
        // No roll about the forward axis (in the feet's heading frame): see `base_targets`.
        tilt_axis.x = 0.0;
    }
    let ang = tilt_axis.norm();
    if ang > 0.0 {
        tilt_axis *= soft_clamp(ang, MAX_TILT_RAD) / ang;
    }
    let yaw = if has_yaw {
        soft_clamp(yaw * alpha, MAX_YAW_RAD)
    } else {
        0.0
    };
    rz(psi_r) * UnitQuaternion::from_scaled_axis(tilt_axis) * rz(yaw)
}

fn smooth_vec2(vecs: &[Vector2<f64>], sigma: f64) -> Vec<Vector2<f64>> {
    let xs = plan::smooth(&vecs.iter().map(|vec| vec.x).collect::<Vec<_>>(), sigma);
    let ys = plan::smooth(&vecs.iter().map(|vec| vec.y).collect::<Vec<_>>(), sigma);
    xs.into_iter()
        .zip(ys)
        .map(|(x, y)| Vector2::new(x, y))
        .collect()
}
