//! The fourteen contact states of the paper (Table I), the states of the
//! grasp POMDP built on them, and the seven actions.
//!
//! The states follow `gripper-model.md`, section 3: "in" and "out" are the
//! side of the link that the object touches (the inside faces the hand's
//! centreline); "slip up" means that the contact point moves along the link
//! toward the palm (friction on the finger `Ft < 0`), "slip down" toward the
//! tip (`Ft > 0`); "roll" and "stick" keep the friction ratio inside the
//! cone, `|Ft / N| <= mu_max`.
//!
//! ```
//! use pomdp_gripper::{ContactState, GraspState};
//!
//! let s = ContactState::from_number(9).unwrap();
//! assert_eq!(s, ContactState::Link2OutSlipUp);
//! assert_eq!(s.to_string(), "9 (Link2 Out Slip Up)");
//! // Splitting the six link-2 states in two gives 6 more states.
//! assert_eq!(GraspState::refined(2, 1).len(), 20);
//! ```

use std::fmt;

/// A contact state of the right finger, numbered as in the paper (the
/// discriminant is the paper's number). The conditions are those of
/// `gripper-model.md`, section 3; all contact states also need
/// `|F| <= Fmax`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum ContactState {
    /// 1: the object touches the inside of the base link (link 1), pushing
    /// the finger open (`tau1 <= 0`); J2 is not loaded, so `theta2 = phi2`
    /// and `theta1 <= phi1`.
    Link1In = 1,
    /// 2: an object corner in the inner crease at J2 (`tau1 <= 0`), on the
    /// line `theta2 = phi2`.
    Tip1In = 2,
    /// 3: the inside of the distal link (`Fn <= 0`), the contact point
    /// sliding up toward J2: `Ft / N` in `[-mu_max, -mu_min]`.
    Link2InSlipUp = 3,
    /// 4: the inside of the distal link, rolling without slip:
    /// `|Ft / N| <= mu_max`.
    Link2InRoll = 4,
    /// 5: the inside of the distal link, the contact point sliding down
    /// toward the tip: `Ft / N` in `[mu_min, mu_max]`.
    Link2InSlipDown = 5,
    /// 6: the fingertip, slipping outward over the object: `T / N` in
    /// `[mu_min, mu_max]`, with `T` the friction along the inward tangent
    /// of the tip's surface.
    Tip2SlipOut = 6,
    /// 7: the fingertip, sticking: `|T / N| <= mu_max`.
    Tip2Stick = 7,
    /// 8: the fingertip, slipping inward: `T / N` in `[-mu_max, -mu_min]`.
    Tip2SlipIn = 8,
    /// 9: the outside of the distal link (`Fn >= 0`), the contact point
    /// sliding up toward J2: `Ft / N` in `[-mu_max, -mu_min]` (the paper's
    /// condition corrected, see `docs/grasp-domain.md`).
    Link2OutSlipUp = 9,
    /// 10: the outside of the distal link, rolling: `|Ft / N| <= mu_max`.
    Link2OutRoll = 10,
    /// 11: the outside of the distal link, the contact point sliding down
    /// toward the tip: `Ft / N` in `[mu_min, mu_max]`.
    Link2OutSlipDown = 11,
    /// 12: the object touches the outer corner at J2, pushing the finger
    /// closed (`tau1 >= 0`), on the line `theta2 = phi2`.
    Tip1Out = 12,
    /// 13: the outside of the base link, pushing the finger closed
    /// (`tau1 >= 0`): `theta2 = phi2` and `theta1 >= phi1`.
    Link1Out = 13,
    /// 14: nothing touches the finger (`F = 0`); the joints rest at
    /// `(phi1, phi2)`.
    NoContact = 14,
}

impl ContactState {
    /// All states in the paper's order.
    pub const ALL: [ContactState; 14] = [
        ContactState::Link1In,
        ContactState::Tip1In,
        ContactState::Link2InSlipUp,
        ContactState::Link2InRoll,
        ContactState::Link2InSlipDown,
        ContactState::Tip2SlipOut,
        ContactState::Tip2Stick,
        ContactState::Tip2SlipIn,
        ContactState::Link2OutSlipUp,
        ContactState::Link2OutRoll,
        ContactState::Link2OutSlipDown,
        ContactState::Tip1Out,
        ContactState::Link1Out,
        ContactState::NoContact,
    ];

    /// The paper's number, 1 to 14 (the index in [`ContactState::ALL`] plus
    /// one).
    pub fn number(self) -> usize {
        self as usize
    }

    /// The state with the paper's number, `None` outside 1 to 14.
    pub fn from_number(n: usize) -> Option<Self> {
        Self::ALL.get(n.wrapping_sub(1)).copied()
    }

    /// The paper's name, as in its Table I (`"Link2 In Slip Down"`).
    pub fn name(self) -> &'static str {
        match self {
            ContactState::Link1In => "Link1 In",
            ContactState::Tip1In => "Tip1 In",
            ContactState::Link2InSlipUp => "Link2 In Slip Up",
            ContactState::Link2InRoll => "Link2 In Roll",
            ContactState::Link2InSlipDown => "Link2 In Slip Down",
            ContactState::Tip2SlipOut => "Tip2 Slip Out",
            ContactState::Tip2Stick => "Tip2 Stick",
            ContactState::Tip2SlipIn => "Tip2 Slip In",
            ContactState::Link2OutSlipUp => "Link2 Out Slip Up",
            ContactState::Link2OutRoll => "Link2 Out Roll",
            ContactState::Link2OutSlipDown => "Link2 Out Slip Down",
            ContactState::Tip1Out => "Tip1 Out",
            ContactState::Link1Out => "Link1 Out",
            ContactState::NoContact => "No Contact",
        }
    }

    /// A name without spaces, for model files (`s5-link2-in-slip-down`).
    pub fn identifier(self) -> String {
        format!(
            "s{}-{}",
            self.number(),
            self.name().to_ascii_lowercase().replace(' ', "-")
        )
    }
}

impl fmt::Display for ContactState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.number(), self.name())
    }
}

/// A state of the (possibly refined) grasp POMDP: a contact state and, for
/// link contacts split into sub-regions, which region of how many
/// (`region = (k, of)`, `k` counted from the joint).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct GraspState {
    /// The paper's contact state.
    pub contact: ContactState,
    /// For a link state split into sub-regions of equal contact length:
    /// `(k, of)`, region `k` (0-based, counted from the link's proximal
    /// joint, J1 for link 1 and J2 for link 2) of `of`. `None` for a whole
    /// state.
    pub region: Option<(usize, usize)>,
    /// Only with No Contact: the object's centre lies between the fingers
    /// (inside the grasp polygon). The paper's No Contact does not make
    /// this distinction; the split model of the pipeline does.
    pub between_fingers: bool,
}

impl GraspState {
    /// The paper's fourteen states, unrefined, in the paper's order.
    pub fn paper_states() -> Vec<GraspState> {
        ContactState::ALL
            .iter()
            .map(|&c| GraspState {
                contact: c,
                region: None,
                between_fingers: false,
            })
            .collect()
    }

    /// The states with link 2 split into `link2` sub-regions of contact
    /// length and link 1 into `link1`; tip, corner and no-contact states
    /// stay whole. With `(1, 1)` (or 0) these are the paper's fourteen. The
    /// order is the paper's, each split state's regions in place, from the
    /// joint outward.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::{ContactState, GraspState};
    ///
    /// // Six link-2 states in two and two link-1 states in two: 12 + 4 + 6.
    /// let states = GraspState::refined(2, 2);
    /// assert_eq!(states.len(), 22);
    /// assert_eq!(states[0].contact, ContactState::Link1In);
    /// assert_eq!(states[0].region, Some((0, 2)));
    /// assert_eq!(states[1].region, Some((1, 2)));
    /// assert_eq!(states[2].contact, ContactState::Tip1In);
    /// assert_eq!(states[2].region, None);
    /// ```
    pub fn refined(link2: usize, link1: usize) -> Vec<GraspState> {
        let mut out = Vec::new();
        for c in ContactState::ALL {
            let parts = match c.number() {
                3..=5 | 9..=11 => link2,
                1 | 13 => link1,
                _ => 1,
            };
            if parts <= 1 {
                out.push(GraspState {
                    contact: c,
                    region: None,
                    between_fingers: false,
                });
            } else {
                out.extend((0..parts).map(|k| GraspState {
                    contact: c,
                    region: Some((k, parts)),
                    between_fingers: false,
                }));
            }
        }
        out
    }

    /// The paper's fourteen states and a fifteenth, No Contact with the
    /// object between the fingers: the joint readings cannot tell it from
    /// No Contact, but its transitions and its Grasp reward differ.
    pub fn split_states() -> Vec<GraspState> {
        let mut states = Self::paper_states();
        states.push(GraspState {
            contact: ContactState::NoContact,
            region: None,
            between_fingers: true,
        });
        states
    }

    /// A name without spaces for model files: the contact state's
    /// [`ContactState::identifier`], with `-r{k}of{n}` (1-based `k`) for a
    /// sub-region or `-between` for No Contact between the fingers
    /// (`s4-link2-in-roll-r1of2`).
    pub fn identifier(&self) -> String {
        if self.between_fingers {
            return format!("{}-between", self.contact.identifier());
        }
        match self.region {
            None => self.contact.identifier(),
            Some((k, of)) => format!("{}-r{}of{of}", self.contact.identifier(), k + 1),
        }
    }

    /// A readable label: the paper's name, with `[k/n]` (1-based `k`) for a
    /// sub-region or "(between the fingers)".
    pub fn label(&self) -> String {
        if self.between_fingers {
            return format!("{} (between the fingers)", self.contact.name());
        }
        match self.region {
            None => self.contact.name().to_string(),
            Some((k, of)) => format!("{} [{}/{of}]", self.contact.name(), k + 1),
        }
    }
}

/// The six motions of the paper and the added Grasp (`gripper-model.md`,
/// section 6). Files spell them in kebab case (`trace-down`), as
/// [`GraspAction::name`] does. Every motion stops early once a contact
/// force exceeds `Fmax`; the simulated versions are in [`crate::actions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GraspAction {
    /// Move the base a fixed distance (`actions.step`, 5 mm by default)
    /// right (+x).
    Right,
    /// Move the base the same distance left (-x).
    Left,
    /// Move the base the same distance up (+y, away from the object).
    Up,
    /// Move the base the same distance down (-y, toward the object).
    Down,
    /// Move the base along `+t2`, the right distal link's direction toward
    /// its tip, until `theta2` returns to `phi2` (within a tolerance, after
    /// a minimum travel) or a maximum travel.
    TraceDown,
    /// Move the base along `-t2`, stopping as [`GraspAction::TraceDown`]
    /// does.
    TraceUp,
    /// Close the hand and end the episode, held or not (the action added to
    /// the paper's six).
    Grasp,
}

impl GraspAction {
    /// The seven actions in their index order in the POMDP: the paper's six
    /// motions, then Grasp.
    pub const ALL: [GraspAction; 7] = [
        GraspAction::Right,
        GraspAction::Left,
        GraspAction::Up,
        GraspAction::Down,
        GraspAction::TraceDown,
        GraspAction::TraceUp,
        GraspAction::Grasp,
    ];

    /// The action's name in files and on the command line (`"trace-down"`),
    /// the same as its serialised form.
    pub fn name(self) -> &'static str {
        match self {
            GraspAction::Right => "right",
            GraspAction::Left => "left",
            GraspAction::Up => "up",
            GraspAction::Down => "down",
            GraspAction::TraceDown => "trace-down",
            GraspAction::TraceUp => "trace-up",
            GraspAction::Grasp => "grasp",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_names_follow_table_one() {
        for (i, s) in ContactState::ALL.iter().enumerate() {
            assert_eq!(s.number(), i + 1);
            assert_eq!(ContactState::from_number(i + 1), Some(*s));
        }
        assert_eq!(ContactState::from_number(0), None);
        assert_eq!(ContactState::from_number(15), None);
        assert_eq!(ContactState::Link2OutSlipDown.name(), "Link2 Out Slip Down");
        assert_eq!(ContactState::Tip2Stick.identifier(), "s7-tip2-stick");
        assert_eq!(GraspAction::ALL.len(), 7);
    }

    #[test]
    fn refinement_counts() {
        assert_eq!(GraspState::refined(1, 1), GraspState::paper_states());
        // Six link-2 states and two link-1 states split in two: 12 + 4 + 6.
        assert_eq!(GraspState::refined(2, 2).len(), 22);
        assert_eq!(GraspState::refined(3, 1).len(), 18 + 2 + 6);
        let ids: std::collections::HashSet<String> = GraspState::refined(2, 2).iter().map(|s| s.identifier()).collect();
        assert_eq!(ids.len(), 22);
    }
}
