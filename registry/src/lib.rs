//! # vpm-registry — the composition root of the `vpm` program
//!
//! The one list of the program's models and plugin commands, used by the `vpm` binary
//! (`cli/src/main.rs`) and the Python module (`python/src/lib.rs`) alike. Adding a model or
//! a command is its plugin crate (with a `program` feature, as `plugins/swe`) plus one line
//! here and one dependency in `Cargo.toml`.
#![forbid(unsafe_code)]

pub use {epdiff, swe, vpm_driver, vpm_matching};

use vpm_driver::Program;

/// The models and commands of the `vpm` program.
pub static PROGRAM: Program = Program {
    models: &[
        &epdiff::program::EPDIFF_H1,
        &epdiff::program::EPDIFF_H1_POTENTIAL,
        &epdiff::quartic_program::EPDIFF_H1_QUARTIC,
        &swe::program::SHALLOW_WATER,
    ],
    commands: &[&vpm_matching::program::MATCH],
    // Scenes written before model.name was required run the paper's model.
    default_model: Some("epdiff-h1"),
};

#[cfg(test)]
mod tests {
    use super::PROGRAM;

    #[test]
    fn names_are_unique() {
        let mut models: Vec<_> = PROGRAM.model_names().collect();
        models.sort_unstable();
        models.dedup();
        assert_eq!(models.len(), PROGRAM.models.len());
        let mut sections: Vec<_> = PROGRAM.commands.iter().map(|c| c.section()).collect();
        sections.sort_unstable();
        sections.dedup();
        assert_eq!(sections.len(), PROGRAM.commands.len());
        let builtin = ["run", "check", "list", "resume", "plot", "sweep"];
        assert!(PROGRAM.commands.iter().all(|c| !builtin.contains(&c.name())));
        if let Some(m) = PROGRAM.default_model {
            assert!(PROGRAM.model(m).is_ok());
        }
    }
}
