//! The case parser under random and mutated input (issue 16 item 6): it never panics, and every
//! refusal names the file and either the key at fault or the line and column of a syntax error.

mod common;

use geosph::scene::{CaseError, Scene};
use proptest::prelude::*;
use std::path::Path;

/// A valid case (the shipped hydrostatic tank) to mutate.
fn good() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/hydrostatic_tank.toml"
    ))
    .unwrap()
}

/// Loads `text` from a file and checks what a refusal says; `Ok(true)` if the case was accepted.
fn load(dir: &Path, text: &str) -> Result<bool, String> {
    let path = common::write_case(dir, "case", text);
    let file = path.display().to_string();
    match Scene::load(&path, &[]) {
        Ok(_) => Ok(true),
        Err(e) => {
            let message = e.to_string();
            if !message.contains(&file) {
                return Err(format!("the message does not name the file: {message}"));
            }
            let located = match &e {
                CaseError::Syntax { line, column, .. } => *line >= 1 && *column >= 1,
                CaseError::Read { .. } => false,
                // an unknown table at the top is named in the reason (unknown field `junk`)
                other => !other.key().is_empty() || message.contains("unknown field `"),
            };
            if located {
                Ok(false)
            } else {
                Err(format!("the refusal names no key or position: {message}"))
            }
        }
    }
}

/// One edit of a case's lines: delete a line, replace a value, duplicate a line, or insert junk.
#[derive(Clone, Debug)]
enum Edit {
    Delete(usize),
    Value(usize, String),
    Duplicate(usize),
    Insert(usize, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    let value = prop_oneof![
        Just("-1.0".to_string()),
        Just("0".to_string()),
        Just("1e300".to_string()),
        Just("nan".to_string()),
        Just("\"text\"".to_string()),
        Just("[1.0]".to_string()),
        Just("[]".to_string()),
        Just("true".to_string()),
        "[a-z_]{1,8}",
        (-1e6f64..1e6).prop_map(|x| format!("{x}")),
    ];
    prop_oneof![
        (0usize..200).prop_map(Edit::Delete),
        ((0usize..200), value).prop_map(|(k, v)| Edit::Value(k, v)),
        (0usize..200).prop_map(Edit::Duplicate),
        ((0usize..200), "[ -~]{0,20}").prop_map(|(k, s)| Edit::Insert(k, s)),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for e in edits {
        let n = lines.len().max(1);
        match e {
            Edit::Delete(k) => {
                if !lines.is_empty() {
                    lines.remove(k % n);
                }
            }
            Edit::Value(k, v) => {
                if let Some(line) = lines.get_mut(k % n) {
                    if let Some((key, _)) = line.split_once('=') {
                        *line = format!("{key}= {v}");
                    }
                }
            }
            Edit::Duplicate(k) => {
                if let Some(line) = lines.get(k % n).cloned() {
                    lines.insert(k % n, line);
                }
            }
            Edit::Insert(k, s) => lines.insert(k % (n + 1), s.clone()),
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_text_is_refused_with_a_place(text in "[ -~\n]{0,200}") {
        let dir = common::temp_dir("fuzz-random");
        let outcome = load(&dir, &text);
        prop_assert!(outcome.is_ok(), "{}", outcome.unwrap_err());
    }

    #[test]
    fn mutated_cases_never_panic_and_refusals_name_a_key(edits in prop::collection::vec(edit(), 1..4)) {
        let dir = common::temp_dir("fuzz-mutated");
        let outcome = load(&dir, &apply(&good(), &edits));
        prop_assert!(outcome.is_ok(), "{}", outcome.unwrap_err());
    }
}

#[test]
fn the_unmutated_case_is_accepted() {
    let dir = common::temp_dir("fuzz-good");
    assert_eq!(load(&dir, &good()), Ok(true));
}
