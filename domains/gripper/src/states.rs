//! The fourteen contact states of the paper (Table I) and the actions.

use std::fmt;

/// A contact state of the right finger, numbered as in the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum ContactState {
    Link1In = 1,
    Tip1In = 2,
    Link2InSlipUp = 3,
    Link2InRoll = 4,
    Link2InSlipDown = 5,
    Tip2SlipOut = 6,
    Tip2Stick = 7,
    Tip2SlipIn = 8,
    Link2OutSlipUp = 9,
    Link2OutRoll = 10,
    Link2OutSlipDown = 11,
    Tip1Out = 12,
    Link1Out = 13,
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

    /// The paper's number, 1 to 14.
    pub fn number(self) -> usize {
        self as usize
    }

    /// The state with the paper's number.
    pub fn from_number(n: usize) -> Option<Self> {
        Self::ALL.get(n.wrapping_sub(1)).copied()
    }

    /// The paper's name.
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
    pub contact: ContactState,
    pub region: Option<(usize, usize)>,
    /// Only with No Contact: the object's centre lies between the fingers
    /// (inside the grasp polygon). The paper's No Contact does not make
    /// this distinction; the split model of the pipeline does.
    pub between_fingers: bool,
}

impl GraspState {
    /// The paper's fourteen states, unrefined.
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
    /// stay whole. With `(1, 1)` these are the paper's fourteen.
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

    /// A name without spaces for model files.
    pub fn identifier(&self) -> String {
        if self.between_fingers {
            return format!("{}-between", self.contact.identifier());
        }
        match self.region {
            None => self.contact.identifier(),
            Some((k, of)) => format!("{}-r{}of{of}", self.contact.identifier(), k + 1),
        }
    }

    /// A readable label.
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

/// The six motions of the paper and the added Grasp (section 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GraspAction {
    /// Move the base a fixed distance right (+x).
    Right,
    /// Left (-x).
    Left,
    /// Up (+y).
    Up,
    /// Down (-y).
    Down,
    /// Along `+t2` until `theta2` returns to `phi2` or a maximum travel.
    TraceDown,
    /// Along `-t2`, the same.
    TraceUp,
    /// Close the hand and end the episode.
    Grasp,
}

impl GraspAction {
    pub const ALL: [GraspAction; 7] = [
        GraspAction::Right,
        GraspAction::Left,
        GraspAction::Up,
        GraspAction::Down,
        GraspAction::TraceDown,
        GraspAction::TraceUp,
        GraspAction::Grasp,
    ];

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
