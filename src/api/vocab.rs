//! One vocabulary from the proto, by one rule: the word for an enum value is its name in
//! `guard.proto` without the enum's prefix, in lower case (`OUTCOME_START_IN_COLLISION` →
//! `start_in_collision`, `PLAN_OUTCOME_NO_PATH` → `no_path`). The CLI's JSON, the metric labels
//! and the load test use these words, and the Python client derives the same ones from its
//! descriptors (`tasguard.vocab`). No table is written by hand: the words come from prost's
//! `as_str_name()`, and the prefix is read off the zero value, which the proto's convention names
//! `<PREFIX>_UNSPECIFIED`. The tests check every value the descriptor set declares.

use std::collections::BTreeMap;

use super::pb;

/// Values are numbered below this in our protos (the tests check the descriptor set).
const MAX_NUMBER: i32 = 256;

/// The words of one enum, by number, computed once.
pub struct Words(BTreeMap<i32, String>);

impl Words {
    /// From an enum's `as_str_name()` by number (`None` where no value has that number).
    fn new(name: impl Fn(i32) -> Option<&'static str>) -> Words {
        let zero = name(0).expect("a proto enum has a zero value");
        let prefix = zero
            .strip_suffix("UNSPECIFIED")
            .expect("the zero value is <PREFIX>_UNSPECIFIED");
        let words = (0..MAX_NUMBER)
            .filter_map(|n| name(n).map(|s| (n, s)))
            .map(|(n, s)| {
                let word = s.strip_prefix(prefix).expect("every value has the prefix");
                (n, word.to_ascii_lowercase())
            })
            .collect();
        Words(words)
    }

    /// The word for a number; `unspecified` for one the proto does not declare.
    pub fn get(&'static self, n: i32) -> &'static str {
        self.0.get(&n).map_or("unspecified", String::as_str)
    }

    /// Every word except `unspecified`, in number order.
    pub fn named(&'static self) -> impl Iterator<Item = &'static str> {
        self.0
            .iter()
            .filter(|(n, _)| **n != 0)
            .map(|(_, w)| w.as_str())
    }
}

/// A generated enum with its words.
pub trait Word: Copy + Into<i32> {
    /// The words of this enum.
    fn words() -> &'static Words;

    /// This value's word.
    fn word(self) -> &'static str {
        Self::words().get(self.into())
    }
}

macro_rules! words {
    ($($e:ty),* $(,)?) => {$(
        impl Word for $e {
            fn words() -> &'static Words {
                static W: std::sync::LazyLock<Words> = std::sync::LazyLock::new(|| {
                    Words::new(|n| <$e>::try_from(n).ok().map(|e| e.as_str_name()))
                });
                &W
            }
        }
    )*};
}

words!(
    pb::Outcome,
    pb::PlanOutcome,
    pb::MotionMode,
    pb::Strategy,
    pb::ExportFormat,
    pb::RebuildState,
    pb::Advice,
    pb::StopCause,
    pb::RangeBound,
);

/// The word for a wire number of enum `E` (`unspecified` for an unknown one).
pub fn word_of<E: Word>(n: i32) -> &'static str {
    E::words().get(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    fn words_by_enum() -> BTreeMap<&'static str, &'static Words> {
        BTreeMap::from([
            ("Outcome", pb::Outcome::words()),
            ("PlanOutcome", pb::PlanOutcome::words()),
            ("MotionMode", pb::MotionMode::words()),
            ("Strategy", pb::Strategy::words()),
            ("ExportFormat", pb::ExportFormat::words()),
            ("RebuildState", pb::RebuildState::words()),
            ("Advice", pb::Advice::words()),
            ("StopCause", pb::StopCause::words()),
            ("RangeBound", pb::RangeBound::words()),
        ])
    }

    /// Every value of every enum in `guard.proto` (read from the descriptor set the daemon
    /// serves for reflection) has its word by the rule, and every enum has its words here.
    #[test]
    fn every_value_of_every_enum_has_its_word() {
        let set = prost_types::FileDescriptorSet::decode(super::super::FILE_DESCRIPTOR_SET)
            .expect("the descriptor set decodes");
        let file = set
            .file
            .iter()
            .find(|f| f.package() == "tasguard.v1")
            .expect("tasguard.v1 in the set");
        let ours = words_by_enum();
        let mut seen = Vec::new();
        for e in &file.enum_type {
            let words = ours
                .get(e.name())
                .unwrap_or_else(|| panic!("enum {} has no words: add it to words!()", e.name()));
            let zero = e.value.iter().find(|v| v.number() == 0).unwrap();
            let prefix = zero.name().strip_suffix("UNSPECIFIED").unwrap();
            for v in &e.value {
                let word = words.get(v.number());
                assert_eq!(
                    format!("{prefix}{}", word.to_ascii_uppercase()),
                    v.name(),
                    "{}",
                    e.name()
                );
                assert!(v.number() == 0 || word != "unspecified", "{}", v.name());
                assert!(word
                    .bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_'));
            }
            assert_eq!(words.0.len(), e.value.len(), "{}", e.name());
            seen.push(e.name());
        }
        assert_eq!(seen.len(), ours.len(), "words for an enum the proto lacks");
    }

    /// The words the README, the CLI's JSON and the metrics document.
    #[test]
    fn the_documented_words() {
        assert_eq!(pb::Outcome::StartInCollision.word(), "start_in_collision");
        assert_eq!(
            pb::Outcome::words().named().collect::<Vec<_>>(),
            ["safe", "contact", "start_in_collision", "undecided"]
        );
        assert_eq!(
            pb::PlanOutcome::words().named().collect::<Vec<_>>(),
            [
                "found",
                "start_blocked",
                "goal_blocked",
                "no_path",
                "undecided"
            ]
        );
        assert_eq!(pb::StopCause::ContactAhead.word(), "contact_ahead");
        assert_eq!(word_of::<pb::Outcome>(0), "unspecified");
        assert_eq!(word_of::<pb::Outcome>(99), "unspecified");
        assert_eq!(word_of::<pb::PlanOutcome>(4), "no_path");
    }
}
