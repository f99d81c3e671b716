//! [`Side`]: which leg, and the names and signs that follow from it.

/// A leg (or its knee, hip, ankle).
///
/// genu's frames keep Z to the subject's right (X anterior, Y proximal or up), so lateral is
/// +Z for a right leg and −Z for a left one: a left leg's points are the mirror image of a
/// right leg's through the sagittal plane (`z → −z`, [`Side::lateral_z`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Side {
    /// Right leg.
    Right,
    /// Left leg.
    Left,
}

impl Side {
    /// Both legs, right first.
    pub const BOTH: [Self; 2] = [Self::Right, Self::Left];

    /// The other leg.
    pub const fn opposite(self) -> Self {
        match self {
            Self::Right => Self::Left,
            Self::Left => Self::Right,
        }
    }

    /// `right` or `left`, as in outputs and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Right => "right",
            Self::Left => "left",
        }
    }

    /// The suffix of OpenSim's names for this leg's bodies, joints, coordinates and muscles
    /// (gait2392's `femur_r`, `knee_angle_l`, `vas_med_r`): `_r` or `_l`.
    pub const fn osim_suffix(self) -> &'static str {
        match self {
            Self::Right => "_r",
            Self::Left => "_l",
        }
    }

    /// The prefix of this leg's marker labels in the Grand Challenge marker set (`RThigh…`,
    /// `LHeel`): `R` or `L`.
    pub const fn initial(self) -> &'static str {
        match self {
            Self::Right => "R",
            Self::Left => "L",
        }
    }

    /// The sign of lateral along genu's Z axis: `1.0` for a right leg, `−1.0` for a left one
    /// (type docs).
    pub const fn lateral_z(self) -> f64 {
        match self {
            Self::Right => 1.0,
            Self::Left => -1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::float_cmp)] // ±1 exactly
    fn each_side_names_itself_and_the_other() {
        for side in Side::BOTH {
            assert_eq!(side.opposite().opposite(), side);
            assert_ne!(side.opposite(), side);
            // The OpenSim suffix is `_` and the name's first letter; the marker prefix is
            // that letter in capitals; lateral is +Z on the right only.
            let first = &side.name()[..1];
            assert_eq!(side.osim_suffix(), format!("_{first}"));
            assert_eq!(side.initial(), first.to_ascii_uppercase());
            assert_eq!(
                side.lateral_z(),
                if side == Side::Right { 1.0 } else { -1.0 }
            );
        }
        assert_eq!(Side::Right.name(), "right");
        assert_eq!(Side::Left.osim_suffix(), "_l");
    }
}
