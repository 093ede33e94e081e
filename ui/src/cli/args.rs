//! Values several commands share. Each enum exists only to derive clap's `ValueEnum` for an engine enum;
//! a `From` impl turns it into that enum where the command runs.

use clap::ValueEnum;

use tapmo::diffusion::sample::Articulate;
use tapmo::motion::articulate::Closing;

/// `--device` of the trainers.
#[derive(Clone, Copy, ValueEnum)]
pub enum DeviceArg {
    Cpu,
    Wgpu,
}

impl From<DeviceArg> for tapmo::compute::Backend {
    fn from(d: DeviceArg) -> Self {
        match d {
            DeviceArg::Cpu => Self::Cpu,
            DeviceArg::Wgpu => Self::Wgpu,
        }
    }
}

/// `--articulate` of `tapmo animate` and `tapmo tearing`: where the joints between handles are closed.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ArticulateArg {
    Off,
    Final,
    EveryStep,
    /// Every step, or final on a rig with chains or free shoulders (the default).
    Auto,
}

impl From<ArticulateArg> for Articulate {
    fn from(a: ArticulateArg) -> Self {
        match a {
            ArticulateArg::Off => Self::Off,
            ArticulateArg::Final => Self::Final,
            ArticulateArg::EveryStep => Self::EveryStep,
            ArticulateArg::Auto => Self::Auto,
        }
    }
}

impl ArticulateArg {
    /// The sampler's default (`Articulate::default()`), so every command closes joints as the app does.
    pub fn default_mode() -> Self {
        match Articulate::default() {
            Articulate::Off => Self::Off,
            Articulate::Final => Self::Final,
            Articulate::EveryStep => Self::EveryStep,
            Articulate::Auto => Self::Auto,
        }
    }

    /// The mode's name in a table.
    pub fn name(self) -> &'static str {
        match self {
            ArticulateArg::Off => "off",
            ArticulateArg::Final => "final",
            ArticulateArg::EveryStep => "every step",
            ArticulateArg::Auto => "auto",
        }
    }
}

/// Classifier-free guidance: the same flags on `animate`, `eval` and `tearing`.
#[derive(Clone, Debug, clap::Args)]
pub struct GuidanceArgs {
    /// Classifier-free guidance scale.
    #[arg(long, default_value_t = tapmo::project::DEFAULT_GUIDANCE)]
    pub guidance: f32,
    /// The noise levels where the guidance applies, as shares of the diffusion's steps ("LOW,HIGH";
    /// 1 is pure noise); elsewhere the text-conditioned prediction alone.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 1.0])]
    pub guidance_interval: Vec<f32>,
}

impl GuidanceArgs {
    /// The scale and interval, checked.
    pub fn options(&self) -> anyhow::Result<(f32, [f32; 2])> {
        let g = self.guidance;
        anyhow::ensure!(
            g.is_finite() && (0.0..=20.0).contains(&g),
            "--guidance {g}: expected 0 to 20"
        );
        let [lo, hi] = match self.guidance_interval[..] {
            [lo, hi] => [lo, hi],
            _ => anyhow::bail!("--guidance-interval: expected two shares, LOW,HIGH"),
        };
        anyhow::ensure!(
            (0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi) && lo <= hi,
            "--guidance-interval {lo},{hi}: expected shares of the diffusion's steps, 0 ≤ LOW ≤ HIGH ≤ 1"
        );
        Ok((g, [lo, hi]))
    }
}

/// Whether planted feet are kept from sliding: the same flag on `animate`, `eval` and `tearing`.
#[derive(Clone, Debug, clap::Args)]
pub struct FeetArgs {
    /// Leave the body's path as the network makes it, planted feet sliding over the ground (by
    /// default the root's path is corrected so that they stay where they land: `motion::feet`).
    #[arg(long)]
    pub free_feet: bool,
    /// Leave the legs as the network moves them, without making the feet step where the body
    /// travels (by default each foot stands while the body passes over it: `motion::steps`).
    #[arg(long)]
    pub no_steps: bool,
}

/// How the joints between handles are closed: the same flags on `animate`, `eval` and `tearing`.
#[derive(Clone, Debug, clap::Args)]
pub struct JointArgs {
    /// Pull of the joint closing towards the network's own translations, per unit of handle mass
    /// against per unit of overlap (small: joints closed hard).
    #[arg(long, default_value_t = tapmo::motion::articulate::DEFAULT_ANCHOR)]
    pub joint_anchor: f64,
    /// How the joints are closed: re-solving translations, or swinging each handle about its joint.
    #[arg(long, value_enum, default_value_t = ClosingArg::Translations)]
    pub closing: ClosingArg,
    /// Most a handle may turn against its neighbour (degrees, or "off") before the joints are closed.
    #[arg(long, default_value_t = JointLimit::default_limit())]
    pub joint_limit: JointLimit,
    /// Most a humanoid's upper arm may turn against the chest (degrees, or "off"; default: off, so a
    /// hand can rise above the head). Only rigs whose joint tree holds an arm chain (upper-arm slot
    /// under the torso, forearm under it) have shoulders; their other joints keep the joint limit.
    #[arg(long)]
    pub shoulder_limit: Option<JointLimit>,
    /// Most a humanoid's forearm may turn against its upper arm (degrees, or "off"; default: the joint
    /// limit). Only the forearms of the arm chains that have shoulders.
    #[arg(long)]
    pub elbow_limit: Option<JointLimit>,
    /// Where the sampler holds the bend limits when it closes the joints at every denoising step: there
    /// and on the finished motion (default), on the finished motion only, or on the finished motion only
    /// where the rig's arms are turned to the motion data's rest (laid limbs, the default; `--no-limbs`: not laid).
    #[arg(long, value_enum)]
    pub limits_at: Option<LimitsAtArg>,
    /// Each joint of the handles' tree where bound pieces touch pulls at least this many times as hard
    /// as the anchor on its lighter handle (0: by the vertices the two handles share).
    #[arg(long, default_value_t = tapmo::motion::articulate::DEFAULT_FLOOR)]
    pub joint_floor: f64,
}

impl JointArgs {
    pub fn options(&self) -> tapmo::motion::articulate::JointOptions {
        tapmo::motion::articulate::JointOptions {
            anchor: self.joint_anchor,
            closing: self.closing.into(),
            limit: self.joint_limit.radians(),
            shoulder_limit: self
                .shoulder_limit
                .map(JointLimit::radians)
                .or(tapmo::motion::articulate::DEFAULT_SHOULDER_LIMIT),
            elbow_limit: self
                .elbow_limit
                .map(JointLimit::radians)
                .or(tapmo::motion::articulate::DEFAULT_ELBOW_LIMIT),
            limits_at: (self.limits_at.map(Into::into))
                .unwrap_or(tapmo::motion::articulate::DEFAULT_LIMITS_AT),
            floor: self.joint_floor,
        }
    }
}

/// `--limits-at`: where the sampler holds the bend limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LimitsAtArg {
    EveryStep,
    Final,
    FinalIfTurned,
}

impl From<LimitsAtArg> for tapmo::motion::articulate::LimitsAt {
    fn from(a: LimitsAtArg) -> Self {
        use tapmo::motion::articulate::LimitsAt;
        match a {
            LimitsAtArg::EveryStep => LimitsAt::EveryStep,
            LimitsAtArg::Final => LimitsAt::Final,
            LimitsAtArg::FinalIfTurned => LimitsAt::FinalIfTurned,
        }
    }
}

/// `--closing`: how the joints are closed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ClosingArg {
    Translations,
    Swing,
    /// Translations re-solved over the joint tree's joints only.
    Tree,
}

impl From<ClosingArg> for Closing {
    fn from(c: ClosingArg) -> Self {
        match c {
            ClosingArg::Translations => Self::Translations,
            ClosingArg::Swing => Self::Swing,
            ClosingArg::Tree => Self::Tree,
        }
    }
}

/// `--joint-limit`: most a handle may turn against its neighbour in the joint tree, in degrees, or
/// `off`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimit(pub Option<f32>);

impl JointLimit {
    /// The sampler's default (`motion::articulate::DEFAULT_LIMIT`).
    pub fn default_limit() -> Self {
        Self(tapmo::motion::articulate::DEFAULT_LIMIT)
    }

    /// In radians, as `JointOptions::limit` takes it.
    pub fn radians(self) -> Option<f32> {
        self.0
    }
}

impl std::fmt::Display for JointLimit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(r) => write!(f, "{}", (r.to_degrees() * 10.0).round() / 10.0),
            None => f.write_str("off"),
        }
    }
}

impl std::str::FromStr for JointLimit {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("off") || s.eq_ignore_ascii_case("none") {
            return Ok(Self(None));
        }
        match s.parse::<f32>() {
            Ok(d) if (0.0..=180.0).contains(&d) => Ok(Self(Some(d.to_radians()))),
            _ => Err(format!(
                "expected degrees from 0 to 180, or \"off\", not {s:?}"
            )),
        }
    }
}

/// `--rigid-pieces`, `--skin-smoothing` and `--no-chains` of the commands that rig a mesh: how the skin
/// is made from the predicted weights.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct SkinArgs {
    /// Bind every separate piece of the mesh (a prop, an armour plate, a fin) that one handle dominates
    /// at least this much (its mean weight over the piece) to that handle alone; the joints between
    /// handles still come from the blend. 0 keeps the predicted blend everywhere.
    #[arg(long, default_value_t = tapmo::handles::SkinOptions::default().rigid_pieces)]
    pub rigid_pieces: f32,
    /// How far the skin spreads the predicted weights (share of the mesh's height); 0 skins with the
    /// predicted blend itself.
    #[arg(long, default_value_t = tapmo::handles::SkinOptions::default().smoothing)]
    pub skin_smoothing: f32,
    /// How far it spreads them inside the arms and legs laid along the surface instead (share of the
    /// height), so that elbows, wrists, knees and ankles bend where they were laid rather than along
    /// the whole limb; at or above --skin-smoothing, limbs are smoothed as the rest.
    #[arg(long, default_value_t = tapmo::handles::SkinOptions::default().limb_smoothing)]
    pub limb_smoothing: f32,
    /// Leave long parts (a neck, a tail) that one handle holds as one piece, instead of giving each a
    /// chain of handles that shares its bend.
    #[arg(long)]
    pub no_chains: bool,
    /// When a rigged character is skinned with its own weights (each of its joints carried onto a
    /// handle, the motion closed at its joints) instead of the predicted ones: where it is made of
    /// rigid parts (≥ 85 % of its vertices bound to one joint alone), always, or never.
    #[arg(long, value_enum, default_value_t = OwnSkinArg::Segmented)]
    pub own_skin: OwnSkinArg,
    /// Keep the network's own arm and leg handles: by default, on a body built like a humanoid (two legs
    /// to the ground, a pair of arms), the arms' and legs' handles are laid along the limbs found on its
    /// surface, whatever its proportions or pose, its arms turned to the motion data's rest
    /// (docs/EVAL.md, sessions 24 and 31).
    #[arg(long)]
    pub no_limbs: bool,
    /// On a rigged humanoid whose surface shows no limbs (a body of separate pieces, three-toed feet),
    /// keep the network's arm and leg handles: by default the limbs its joints' names say (UpperArm.L,
    /// LowerLeg.R…) are laid as found ones are (docs/EVAL.md, session 38). Nothing to do with
    /// --no-limbs.
    #[arg(long)]
    pub predicted_parts: bool,
}

/// `--own-skin`: see [`tapmo::handles::own_skin::OwnSkin`].
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OwnSkinArg {
    /// Where the character is made of rigid parts (the default).
    Segmented,
    Always,
    Never,
}

impl From<OwnSkinArg> for tapmo::handles::own_skin::OwnSkin {
    fn from(a: OwnSkinArg) -> Self {
        match a {
            OwnSkinArg::Segmented => Self::Segmented,
            OwnSkinArg::Always => Self::Always,
            OwnSkinArg::Never => Self::Never,
        }
    }
}

impl SkinArgs {
    /// Sets the predictor to make the skin as asked.
    pub fn apply(&self, predictor: &mut tapmo::handles::HandlePredictor) -> anyhow::Result<()> {
        predictor
            .set_skin(tapmo::handles::SkinOptions {
                rigid_pieces: self.rigid_pieces,
                smoothing: self.skin_smoothing,
                limb_smoothing: self.limb_smoothing,
                chains: !self.no_chains,
                own_skin: self.own_skin.into(),
                limbs: !self.no_limbs,
                joint_parts: !self.predicted_parts,
            })
            .map_err(|e| {
                anyhow::anyhow!("--rigid-pieces / --skin-smoothing / --limb-smoothing: {e}")
            })
    }
}

/// The log lines on how a prediction made its skin: the character's own skin, the pieces bound.
pub fn skin_lines(pred: &tapmo::handles::Prediction) -> impl Iterator<Item = String> {
    [
        limbs_line(&pred.limbs),
        own_skin_line(pred.own_skin.as_ref()),
        pieces_line(&pred.pieces),
    ]
    .into_iter()
    .flatten()
}

/// "; arms turned to the motion data's rest: …" for a log line.
fn turns_line(report: &tapmo::handles::limbs::LimbReport) -> String {
    let turns: Vec<String> = (report.arm_turns.iter())
        .map(|(limb, turn, _)| {
            let (axis, angle) = glam::Quat::from_mat3(turn).to_axis_angle();
            format!(
                "{limb:?} {:.0}° about [{:.2} {:.2} {:.2}]",
                angle.to_degrees(),
                axis.x,
                axis.y,
                axis.z
            )
        })
        .collect();
    let turns = if turns.is_empty() {
        "none".to_string()
    } else {
        turns.join(", ")
    };
    format!("; arms turned to the motion data's rest: {turns}")
}

/// The limbs laid along a humanoid's surface, for a log line; `None` when none were.
fn limbs_line(report: &tapmo::handles::limbs::LimbReport) -> Option<String> {
    use tapmo::handles::limbs::Limb;
    let mirror = tapmo::handles::mirror::SYMMETRIC;
    let mirrored = match report.mirrored {
        m if m >= mirror => format!(
            "left and right made one ({:.0} % of the vertices have a mirror image)",
            m * 100.0
        ),
        m if m > 0.0 => format!(
            "left and right left as they are (only {:.0} % of the vertices have a mirror image)",
            m * 100.0
        ),
        _ => "left and right left as they are (no mirror plane)".to_string(),
    };
    let named = report
        .joints_not_named
        .as_ref()
        .map_or(String::new(), |why| {
            format!("no parts from its skeleton ({why}); ")
        });
    if let Some(why) = &report.not_laid {
        return Some(format!(
            "{named}limbs not laid, the network's weights kept: {why}; {mirrored}"
        ));
    }
    (!report.limbs.is_empty()).then(|| {
        let limbs: Vec<String> = report
            .limbs
            .iter()
            .map(|(limb, b)| {
                // A quadruped's front legs lie on the arm slots.
                let limb = match (report.four_legs, limb) {
                    (true, Limb::ArmL) => "front leg L".to_string(),
                    (true, Limb::ArmR) => "front leg R".to_string(),
                    (true, Limb::LegL) => "hind leg L".to_string(),
                    (true, Limb::LegR) => "hind leg R".to_string(),
                    (false, l) => format!("{l:?}"),
                };
                format!(
                    "{limb} {:.2} → {:.2} h ({} vertices)",
                    b.root_distance,
                    b.tip_distance,
                    b.vertices.len()
                )
            })
            .collect();
        if report.four_legs {
            return format!(
                "{named}four legs laid along the surface (the front legs on the arm slots, turning as the hind legs): {}; {mirrored}; {:.1} % of the weight moved",
                limbs.join(", "),
                report.moved * 100.0
            );
        }
        let covered = |c: f32| format!("{:.0} %", c * 100.0);
        let found = match (report.from_joints > 0, report.joints_covered) {
            (true, Some(c)) => format!(
                "limbs found from its skeleton's names ({} joints) and laid, not the surface's (they hold only {} of a limb its joints name)",
                report.from_joints,
                covered(c)
            ),
            (true, None) => format!(
                "limbs found from its skeleton's names ({} joints) and laid",
                report.from_joints
            ),
            (false, Some(c)) => format!(
                "{named}limbs laid along the surface (they hold at least {} of each limb its joints name)",
                covered(c)
            ),
            (false, None) => format!("{named}limbs laid along the surface"),
        };
        format!(
            "{found}: {}; {mirrored}; {:.1} % of the weight moved{}",
            limbs.join(", "),
            report.moved * 100.0,
            turns_line(report)
        )
    })
}

/// How a rigged character's own skin went onto its handles, or why it was not used, for a log line;
/// `None` for a mesh without a skin.
fn own_skin_line(report: Option<&tapmo::handles::own_skin::OwnSkinReport>) -> Option<String> {
    report.map(|r| {
        if r.used {
            format!(
                "skinned with its own weights: {} joints onto {} handles ({:.0} % of its vertices on one joint alone; --own-skin never uses the predicted weights)",
                r.joints,
                r.handles,
                100.0 * r.rigid
            )
        } else if r.rigid >= tapmo::handles::own_skin::SEGMENTED {
            "skinned with the predicted weights, as asked (--own-skin never)".to_string()
        } else {
            format!(
                "skinned with the predicted weights: its own skin blends its parts ({:.0} % of its vertices on one joint alone; --own-skin always uses it)",
                100.0 * r.rigid
            )
        }
    })
}

/// What binding did to one mesh, for a log line; `None` when nothing was bound.
fn pieces_line(report: &tapmo::handles::pieces::PieceReport) -> Option<String> {
    (report.rigid > 0).then(|| {
        format!(
            "{} of {} separate pieces bound to one handle ({:.1} % of the vertices; --rigid-pieces 0 keeps the blend)",
            report.rigid,
            report.pieces,
            100.0 * report.rigid_vertex_share
        )
    })
}

#[cfg(test)]
mod tests {
    use super::GuidanceArgs;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        guidance: GuidanceArgs,
    }

    fn options(args: &[&str]) -> anyhow::Result<(f32, [f32; 2])> {
        let cli = Cli::try_parse_from(std::iter::once("tapmo").chain(args.iter().copied()))?;
        cli.guidance.options()
    }

    #[test]
    fn guidance_interval_is_two_shares_in_order() {
        let default = options(&[]).unwrap();
        assert_eq!(default, (tapmo::project::DEFAULT_GUIDANCE, [0.0, 1.0]));
        let (g, interval) =
            options(&["--guidance", "2.5", "--guidance-interval", "0.5,1"]).unwrap();
        assert_eq!((g, interval), (2.5, [0.5, 1.0]));
        for bad in ["0.6,0.2", "0.5", "0,1.5", "0,0.5,1"] {
            let e = options(&["--guidance-interval", bad])
                .unwrap_err()
                .to_string();
            assert!(e.contains("--guidance-interval"), "{bad}: {e}");
        }
        let e = options(&["--guidance", "30"]).unwrap_err().to_string();
        assert!(e.contains("--guidance 30"), "{e}");
    }
}
