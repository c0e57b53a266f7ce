//! What a rapier collider stands for, kept in its `user_data`.

/// The owner of a collider: a robot body (model body index, or a test body's index), an
/// environment surface or an obstacle (index in the environment's lists).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColliderTag {
    Robot(usize),
    Surface(usize),
    Obstacle(usize),
}

const KIND_SHIFT: u32 = 64;

impl ColliderTag {
    pub fn encode(self) -> u128 {
        let (kind, index) = match self {
            ColliderTag::Robot(i) => (1u128, i),
            ColliderTag::Surface(i) => (2, i),
            ColliderTag::Obstacle(i) => (3, i),
        };
        (kind << KIND_SHIFT) | index as u128
    }

    pub fn decode(data: u128) -> Option<Self> {
        let index = (data & u64::MAX as u128) as usize;
        match data >> KIND_SHIFT {
            1 => Some(ColliderTag::Robot(index)),
            2 => Some(ColliderTag::Surface(index)),
            3 => Some(ColliderTag::Obstacle(index)),
            _ => None,
        }
    }

    /// Whether the collider belongs to the environment.
    pub fn is_environment(self) -> bool {
        !matches!(self, ColliderTag::Robot(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_round_trip_and_untagged_is_none() {
        for t in [
            ColliderTag::Robot(0),
            ColliderTag::Robot(44),
            ColliderTag::Surface(3),
            ColliderTag::Obstacle(usize::MAX >> 1),
        ] {
            assert_eq!(ColliderTag::decode(t.encode()), Some(t));
        }
        assert_eq!(ColliderTag::decode(0), None);
    }
}
