//! The three human skeletons the pipeline meets: SMPL-X 55 joints (what `SMPLX_Skeleton`
//! runs on), the 52-joint GCDance order (SMPL-X without jaw and eyes, what [`crate::Motion`]
//! stores) and SMPL 24 joints (AIST++ / EDGE). Names, parents and rest joints are
//! gcdance-spec.md Appendix A and B (GC `vis.py`, FineDance `smplx_neu_J_1.npy`).

/// Number of SMPL-X joints (with jaw and the two eyes).
pub const N_SMPLX: usize = 55;
/// Number of GCDance joints (SMPL-X without jaw and eyes).
pub const N_GCDANCE: usize = 52;
/// Number of SMPL joints.
pub const N_SMPL: usize = 24;
/// Number of SMPL-X body joints (pelvis .. right wrist), shared by all three skeletons.
pub const N_BODY: usize = 22;

/// SMPL-X joint names in index order (the `smplx` library's `JOINT_NAMES[:55]`).
pub const SMPLX_NAMES: [&str; N_SMPLX] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "jaw",
    "left_eye_smplhf",
    "right_eye_smplhf",
    "left_index1",
    "left_index2",
    "left_index3",
    "left_middle1",
    "left_middle2",
    "left_middle3",
    "left_pinky1",
    "left_pinky2",
    "left_pinky3",
    "left_ring1",
    "left_ring2",
    "left_ring3",
    "left_thumb1",
    "left_thumb2",
    "left_thumb3",
    "right_index1",
    "right_index2",
    "right_index3",
    "right_middle1",
    "right_middle2",
    "right_middle3",
    "right_pinky1",
    "right_pinky2",
    "right_pinky3",
    "right_ring1",
    "right_ring2",
    "right_ring3",
    "right_thumb1",
    "right_thumb2",
    "right_thumb3",
];

/// SMPL-X parents (`smplx_parents` of GC `vis.py`); -1 for the root.
pub const SMPLX_PARENTS: [i32; N_SMPLX] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15, 20, 25,
    26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49,
    50, 21, 52, 53,
];

/// Parents in the 52-joint GCDance order (`smplh_parents` of GC `vis.py`).
pub const GCDANCE_PARENTS: [i32; N_GCDANCE] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 22, 23, 20, 25,
    26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49,
    50,
];

/// SMPL-X neutral rest joints J (metres, y-up): the float32 values of FineDance
/// `smplx_neu_J_1.npy` (spec Appendix A, which prints them rounded), written as the shortest
/// decimals that parse back to exactly the bytes of `golden/fk/rest_joints.npy`.
pub const SMPLX_REST_JOINTS: [[f32; 3]; N_SMPLX] = [
    [0.0031232573, -0.35140747, 0.012036551],
    [0.06131266, -0.44417092, -0.013964635],
    [-0.060144216, -0.4553155, -0.00921382],
    [0.0003605655, -0.24151686, -0.015581083],
    [0.11600812, -0.8229244, -0.023360701],
    [-0.10435417, -0.8176955, -0.0260377],
    [0.009808263, -0.109663606, -0.021521065],
    [0.07255466, -1.2259839, -0.055236645],
    [-0.08893737, -1.2284234, -0.046229966],
    [-0.0015221529, -0.057428457, 0.0069258306],
    [0.11981198, -1.2839811, 0.062979676],
    [-0.12774977, -1.2867517, 0.072819024],
    [-0.013686611, 0.10773861, -0.02468951],
    [0.044842005, 0.027515277, -0.00029464904],
    [-0.04921708, 0.026910221, -0.0064740703],
    [0.011096874, 0.26819038, -0.0039522466],
    [0.16408104, 0.0852433, -0.01575559],
    [-0.15179482, 0.08043467, -0.019142598],
    [0.4182039, 0.0130927805, -0.05821444],
    [-0.4229444, 0.04394219, -0.045609687],
    [0.67019063, 0.03631401, -0.06068652],
    [-0.6722118, 0.039409645, -0.06093487],
    [-0.004667762, 0.2676707, -0.009591399],
    [0.031599283, 0.3108321, 0.062195174],
    [-0.03159987, 0.31083193, 0.062194344],
    [0.77209264, 0.027625864, -0.041335385],
    [0.8040411, 0.029844131, -0.038324937],
    [0.826586, 0.02749405, -0.038270373],
    [0.7795882, 0.02998634, -0.06466734],
    [0.81019944, 0.030793745, -0.06869],
    [0.8337146, 0.028785001, -0.072804205],
    [0.7542375, 0.021774674, -0.10443614],
    [0.7697083, 0.0206431, -0.11643556],
    [0.7852416, 0.018978532, -0.12765253],
    [0.76763463, 0.027046373, -0.08803119],
    [0.7956817, 0.028531838, -0.09329713],
    [0.8185036, 0.027073551, -0.10039142],
    [0.7108265, 0.018337285, -0.035075642],
    [0.72784185, 0.0193131, -0.010097504],
    [0.7483652, 0.014153541, 0.0054255715],
    [-0.7720924, 0.027626783, -0.041334923],
    [-0.8040408, 0.029844671, -0.038324088],
    [-0.82658565, 0.027495291, -0.038268693],
    [-0.7795881, 0.029987698, -0.064668685],
    [-0.8101993, 0.030795172, -0.06869151],
    [-0.8337147, 0.028785843, -0.072805576],
    [-0.7542384, 0.021775207, -0.10443778],
    [-0.7697089, 0.020643137, -0.116436556],
    [-0.7852423, 0.018978406, -0.12765285],
    [-0.7676351, 0.02704771, -0.08803362],
    [-0.7956818, 0.02853291, -0.09329949],
    [-0.81850386, 0.02707412, -0.100392245],
    [-0.71082497, 0.01833522, -0.03507352],
    [-0.72784036, 0.019311322, -0.010095943],
    [-0.74836576, 0.0141541185, 0.005425603],
];

/// SMPL joint names (SMPL-X body names plus the two SMPL hand joints).
pub const SMPL_NAMES: [&str; N_SMPL] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// SMPL parents (GC `vis.py` `SMPLSkeleton`, spec Appendix B).
pub const SMPL_PARENTS: [i32; N_SMPL] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
];

/// SMPL parent-relative rest offsets used by EDGE (metres, y-up; spec Appendix B).
pub const SMPL_OFFSETS: [[f64; 3]; N_SMPL] = [
    [0.0, 0.0, 0.0],
    [0.05858135, -0.08228004, -0.01766408],
    [-0.06030973, -0.09051332, -0.01354254],
    [0.00443945, 0.12440352, -0.03838522],
    [0.04345142, -0.38646945, 0.008037],
    [-0.04325663, -0.38368791, -0.00484304],
    [0.00448844, 0.1379564, 0.02682033],
    [-0.01479032, -0.42687458, -0.037428],
    [0.01905555, -0.4200455, -0.03456167],
    [-0.00226458, 0.05603239, 0.00285505],
    [0.04105436, -0.06028581, 0.12204243],
    [-0.03483987, -0.06210566, 0.13032329],
    [-0.0133902, 0.21163553, -0.03346758],
    [0.07170245, 0.11399969, -0.01889817],
    [-0.08295366, 0.11247234, -0.02370739],
    [0.01011321, 0.08893734, 0.05040987],
    [0.12292141, 0.04520509, -0.019046],
    [-0.11322832, 0.04685326, -0.00847207],
    [0.2553319, -0.01564902, -0.02294649],
    [-0.26012748, -0.01436928, -0.03126873],
    [0.26570925, 0.01269811, -0.00737473],
    [-0.26910836, 0.00679372, -0.00602676],
    [0.08669055, -0.01063603, -0.01559429],
    [-0.0887537, -0.00865157, -0.01010708],
];

/// SMPL-X index of GCDance joint `j` (jaw and eyes are inserted at 22, 23, 24, so hand
/// joints shift by 3; `golden/fk/insertion_rule.json`).
pub const fn gcdance_to_smplx(j: usize) -> usize {
    if j < N_BODY {
        j
    } else {
        j + 3
    }
}

/// GCDance index of SMPL-X joint `k`, or `None` for jaw and eyes.
pub const fn smplx_to_gcdance(k: usize) -> Option<usize> {
    if k < N_BODY {
        Some(k)
    } else if k < 25 {
        None
    } else {
        Some(k - 3)
    }
}

/// Names in the 52-joint GCDance order (the `smplh_joints` list of GC `vis.py`).
pub fn gcdance_names() -> [&'static str; N_GCDANCE] {
    std::array::from_fn(|j| SMPLX_NAMES[gcdance_to_smplx(j)])
}

/// The SMPL-X rest joints in f64.
pub fn smplx_rest_joints_f64() -> [[f64; 3]; N_SMPLX] {
    std::array::from_fn(|i| SMPLX_REST_JOINTS[i].map(f64::from))
}

/// Parent-relative rest offsets of SMPL-X (`rel_0 = J_0`, `rel_i = J_i - J_parent(i)`),
/// in f64 from the f32 table (the official f32 run differs from this by < 2e-7).
pub fn smplx_rest_offsets() -> [[f64; 3]; N_SMPLX] {
    std::array::from_fn(|i| {
        let j = SMPLX_REST_JOINTS[i];
        match SMPLX_PARENTS[i] {
            p if p < 0 => j.map(f64::from),
            p => {
                let q = SMPLX_REST_JOINTS[p as usize];
                [
                    f64::from(j[0]) - f64::from(q[0]),
                    f64::from(j[1]) - f64::from(q[1]),
                    f64::from(j[2]) - f64::from(q[2]),
                ]
            }
        }
    })
}

/// Skeletons by name, for `motion info` and format records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SkeletonKind {
    /// SMPL-X 55 joints.
    Smplx,
    /// GCDance 52 joints (SMPL-X without jaw and eyes).
    Gcdance,
    /// SMPL 24 joints.
    Smpl,
}

impl SkeletonKind {
    pub fn joint_count(self) -> usize {
        match self {
            SkeletonKind::Smplx => N_SMPLX,
            SkeletonKind::Gcdance => N_GCDANCE,
            SkeletonKind::Smpl => N_SMPL,
        }
    }

    pub fn parents(self) -> &'static [i32] {
        match self {
            SkeletonKind::Smplx => &SMPLX_PARENTS,
            SkeletonKind::Gcdance => &GCDANCE_PARENTS,
            SkeletonKind::Smpl => &SMPL_PARENTS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_precede_children() {
        for kind in [
            SkeletonKind::Smplx,
            SkeletonKind::Gcdance,
            SkeletonKind::Smpl,
        ] {
            let p = kind.parents();
            assert_eq!(p.len(), kind.joint_count());
            assert_eq!(p[0], -1);
            for (i, &q) in p.iter().enumerate().skip(1) {
                assert!(q >= 0 && (q as usize) < i, "{kind:?} joint {i} parent {q}");
            }
        }
    }

    #[test]
    fn gcdance_parents_are_smplx_parents_without_jaw_and_eyes() {
        for (j, &pj) in GCDANCE_PARENTS.iter().enumerate() {
            let k = gcdance_to_smplx(j);
            assert_eq!(smplx_to_gcdance(k), Some(j));
            let pk = SMPLX_PARENTS[k];
            if pj < 0 {
                assert_eq!(pk, -1);
            } else {
                assert_eq!(gcdance_to_smplx(pj as usize) as i32, pk, "joint {j}");
            }
        }
        assert_eq!(gcdance_names()[22], "left_index1");
        assert_eq!(smplx_to_gcdance(22), None);
    }

    #[test]
    fn smpl_body_matches_smplx_body() {
        assert_eq!(&SMPL_PARENTS[..N_BODY], &SMPLX_PARENTS[..N_BODY]);
        assert_eq!(&SMPL_NAMES[..N_BODY], &SMPLX_NAMES[..N_BODY]);
    }
}
