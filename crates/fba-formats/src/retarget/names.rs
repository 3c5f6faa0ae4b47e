//! Name maps from common motion-capture rigs onto H-Anim joints.
//!
//! Names are compared after normalising: anything up to a `:` is dropped (`mixamorig:Hips`),
//! letters are lower-cased and `_`, `-`, `.` and spaces removed (`UpperArm_L` → `upperarml`).
//! Each table lists the normalised names fba knows for one H-Anim joint; spine and neck joints are
//! found by position in the chain from the hips to the head (see [`super::map`]).

/// Which hand a side-less hand rig (ManipNet's `WRIST`, `INDEX_MCP`, …) is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Side {
    /// The left hand (default).
    #[default]
    Left,
    /// The right hand.
    Right,
}

/// Normalised form of a joint name.
pub fn normalise(name: &str) -> String {
    let base = name.rsplit(':').next().unwrap_or(name);
    base.chars()
        .filter(|c| !matches!(c, '_' | '-' | '.' | ' '))
        .flat_map(|c| c.to_lowercase())
        .collect()
}

/// Names of the hips (mapped to `HumanoidRoot`).
pub const HIPS: &[&str] = &["hips", "hip", "pelvis", "root"];
/// Names of the head (mapped to `skullbase`).
pub const HEAD: &[&str] = &["head"];

/// Per-side limb tables: (H-Anim joint without the `l_`/`r_` prefix, left names, right names).
pub const LIMBS: &[(&str, &[&str], &[&str])] = &[
    (
        "sternoclavicular",
        &[
            "shoulderl",
            "leftshoulder",
            "lclavicle",
            "leftcollar",
            "lcollar",
            "claviclel",
            "leftclavicle",
        ],
        &[
            "shoulderr",
            "rightshoulder",
            "rclavicle",
            "rightcollar",
            "rcollar",
            "clavicler",
            "rightclavicle",
        ],
    ),
    (
        "shoulder",
        &[
            "upperarml",
            "leftarm",
            "lhumerus",
            "leftupperarm",
            "lshldr",
            "arml",
        ],
        &[
            "upperarmr",
            "rightarm",
            "rhumerus",
            "rightupperarm",
            "rshldr",
            "armr",
        ],
    ),
    (
        "elbow",
        &[
            "lowerarml",
            "leftforearm",
            "lradius",
            "leftlowerarm",
            "lforearm",
            "forearml",
            "leftelbow",
            "elbowl",
        ],
        &[
            "lowerarmr",
            "rightforearm",
            "rradius",
            "rightlowerarm",
            "rforearm",
            "forearmr",
            "rightelbow",
            "elbowr",
        ],
    ),
    (
        "wrist",
        &["handl", "lefthand", "lwrist", "leftwrist", "wristl"],
        &["handr", "righthand", "rwrist", "rightwrist", "wristr"],
    ),
    (
        "hip",
        &[
            "upperlegl",
            "leftupleg",
            "lfemur",
            "leftupperleg",
            "leftthigh",
            "lthigh",
            "thighl",
        ],
        &[
            "upperlegr",
            "rightupleg",
            "rfemur",
            "rightupperleg",
            "rightthigh",
            "rthigh",
            "thighr",
        ],
    ),
    (
        "knee",
        &[
            "lowerlegl",
            "leftleg",
            "ltibia",
            "leftlowerleg",
            "leftshin",
            "lshin",
            "shinl",
            "leftknee",
            "kneel",
        ],
        &[
            "lowerlegr",
            "rightleg",
            "rtibia",
            "rightlowerleg",
            "rightshin",
            "rshin",
            "shinr",
            "rightknee",
            "kneer",
        ],
    ),
    (
        "ankle",
        &["footl", "leftfoot", "lfoot", "leftankle", "anklel"],
        &["footr", "rightfoot", "rfoot", "rightankle", "ankler"],
    ),
    (
        "metatarsal",
        &[
            "toesl",
            "lefttoebase",
            "ltoes",
            "lefttoes",
            "lefttoe",
            "toel",
            "toebasel",
        ],
        &[
            "toesr",
            "righttoebase",
            "rtoes",
            "righttoes",
            "righttoe",
            "toer",
            "toebaser",
        ],
    ),
];

/// Finger joints of rigs that name the side (Mixamo, CMU, generic): H-Anim joint without prefix,
/// then the name without the side word (`lefthand` + `index1`).
pub const FINGERS: &[(&str, &[&str])] = &[
    ("thumb1", &["thumb1"]),
    ("thumb2", &["thumb2"]),
    ("thumb3", &["thumb3"]),
    ("index1", &["index1"]),
    ("index2", &["index2"]),
    ("index3", &["index3"]),
    ("middle1", &["middle1"]),
    ("middle2", &["middle2"]),
    ("middle3", &["middle3"]),
    ("ring1", &["ring1"]),
    ("ring2", &["ring2"]),
    ("ring3", &["ring3"]),
    ("pinky1", &["pinky1"]),
    ("pinky2", &["pinky2"]),
    ("pinky3", &["pinky3"]),
];

/// Side-less hand rigs (ManipNet): normalised name → H-Anim joint without prefix. `THUMB_IP_FE`
/// has no H-Anim counterpart (H-Anim's thumb has three joints, ManipNet's four).
pub const HAND_ONLY: &[(&str, &str)] = &[
    ("wrist", "wrist"),
    ("thumbcmcfe", "thumb1"),
    ("thumbcmcaa", "thumb2"),
    ("thumbmcpfe", "thumb3"),
    ("indexmcp", "index1"),
    ("indexpipfe", "index2"),
    ("indexdipfe", "index3"),
    ("middlemcp", "middle1"),
    ("middlepipfe", "middle2"),
    ("middledipfe", "middle3"),
    ("ringmcp", "ring1"),
    ("ringpipfe", "ring2"),
    ("ringdipfe", "ring3"),
    ("pinkymcp", "pinky1"),
    ("pinkypipfe", "pinky2"),
    ("pinkydipfe", "pinky3"),
];

/// H-Anim vertebrae for a spine of `n` source joints between the hips and the neck, bottom up.
pub fn spine_targets(n: usize) -> &'static [&'static str] {
    match n {
        0 => &[],
        1 => &["vt6"],
        2 => &["vl1", "vt6"],
        3 => &["vl3", "vt10", "vt5"],
        4 => &["vl3", "vt12", "vt8", "vt4"],
        _ => &["vl4", "vl2", "vt11", "vt8", "vt5"],
    }
}

/// H-Anim vertebrae for a neck of `n` source joints between the spine and the head.
pub fn neck_targets(n: usize) -> &'static [&'static str] {
    match n {
        0 => &[],
        1 => &["vc4"],
        2 => &["vc7", "vc3"],
        _ => &["vc7", "vc5", "vc2"],
    }
}
