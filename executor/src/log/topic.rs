//! Topic names of the run log, and their parsing back (one fixed topic per robot-wide record,
//! one topic per contact for the per-contact records).

use std::fmt;

use super::LogError;

/// A channel of the log.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Topic {
    Joints,
    Contact(String),
    Com,
    Balance,
    Friction(String),
    Trajectory(String),
    Fsm,
    Timing,
    GroundTruthBase,
    GroundTruthContact(String),
}

const CONTACTS: &str = "/contacts/";
const FRICTION: &str = "/friction/";
const TRAJECTORY: &str = "/trajectory/";
const GROUND_TRUTH_CONTACTS: &str = "/ground_truth/contacts/";

impl Topic {
    /// The topic of `name` (e.g. `/contacts/RightHandPad`), or `None` for a topic this log
    /// format does not have.
    pub fn parse(name: &str) -> Option<Topic> {
        let contact = |prefix: &str| {
            name.strip_prefix(prefix)
                .filter(|c| check_contact_name(c).is_ok())
                .map(str::to_owned)
        };
        Some(match name {
            "/joints" => Topic::Joints,
            "/com" => Topic::Com,
            "/balance" => Topic::Balance,
            "/fsm" => Topic::Fsm,
            "/timing" => Topic::Timing,
            "/ground_truth/base" => Topic::GroundTruthBase,
            _ => {
                if let Some(c) = contact(GROUND_TRUTH_CONTACTS) {
                    Topic::GroundTruthContact(c)
                } else if let Some(c) = contact(CONTACTS) {
                    Topic::Contact(c)
                } else if let Some(c) = contact(FRICTION) {
                    Topic::Friction(c)
                } else if let Some(c) = contact(TRAJECTORY) {
                    Topic::Trajectory(c)
                } else {
                    return None;
                }
            }
        })
    }
}

impl fmt::Display for Topic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Topic::Joints => f.write_str("/joints"),
            Topic::Contact(c) => write!(f, "{CONTACTS}{c}"),
            Topic::Com => f.write_str("/com"),
            Topic::Balance => f.write_str("/balance"),
            Topic::Friction(c) => write!(f, "{FRICTION}{c}"),
            Topic::Trajectory(c) => write!(f, "{TRAJECTORY}{c}"),
            Topic::Fsm => f.write_str("/fsm"),
            Topic::Timing => f.write_str("/timing"),
            Topic::GroundTruthBase => f.write_str("/ground_truth/base"),
            Topic::GroundTruthContact(c) => write!(f, "{GROUND_TRUTH_CONTACTS}{c}"),
        }
    }
}

/// A contact name can be a topic's last segment: non-empty, no `/`, no whitespace or control
/// characters.
pub fn check_contact_name(name: &str) -> Result<(), LogError> {
    if name.is_empty()
        || name
            .chars()
            .any(|c| c == '/' || c.is_whitespace() || c.is_control())
    {
        return Err(LogError::BadContactName {
            name: name.to_owned(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_parses_back_to_itself() {
        let c = || "RightHandPad".to_owned();
        for t in [
            Topic::Joints,
            Topic::Contact(c()),
            Topic::Com,
            Topic::Balance,
            Topic::Friction(c()),
            Topic::Trajectory(c()),
            Topic::Fsm,
            Topic::Timing,
            Topic::GroundTruthBase,
            Topic::GroundTruthContact(c()),
        ] {
            assert_eq!(Topic::parse(&t.to_string()), Some(t));
        }
    }

    #[test]
    fn foreign_topics_and_bad_contact_names_do_not_parse() {
        for name in [
            "/tf",
            "/contacts/",
            "/contacts/a/b",
            "/friction/a b",
            "joints",
            "",
        ] {
            assert_eq!(Topic::parse(name), None, "{name}");
        }
        assert!(check_contact_name("Left Foot").is_err());
        assert!(check_contact_name("LeftFoot").is_ok());
    }
}
