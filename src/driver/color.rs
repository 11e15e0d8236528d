//! Whether to colour what goes to a terminal: the diagnostics (miette) and the progress
//! bars. The rule, as common command-line tools read the environment (anstream's order):
//! `NO_COLOR` set to anything but the empty string turns colour off; otherwise
//! `CLICOLOR_FORCE` set to anything but `0` turns it on even when the stream is not a
//! terminal; otherwise `CLICOLOR=0` turns it off; otherwise colour is on exactly when the
//! stream is a terminal whose `TERM` is not `dumb`.

use std::io::IsTerminal;

/// The decision for a stream that is (`terminal`) or is not a terminal, given the
/// environment lookup `var`.
pub fn decide(terminal: bool, var: &dyn Fn(&str) -> Option<String>) -> bool {
    let set = |k: &str| var(k).filter(|v| !v.is_empty());
    if set("NO_COLOR").is_some() {
        return false;
    }
    if set("CLICOLOR_FORCE").is_some_and(|v| v != "0") {
        return true;
    }
    if set("CLICOLOR").is_some_and(|v| v == "0") {
        return false;
    }
    terminal && var("TERM").is_none_or(|t| t != "dumb")
}

/// Colour on stderr, from the process's environment.
pub fn stderr() -> bool {
    decide(std::io::stderr().is_terminal(), &|k| std::env::var(k).ok())
}

#[cfg(test)]
mod tests {
    use super::decide;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn the_environment_decides_in_order() {
        assert!(decide(true, &env(&[])));
        assert!(!decide(false, &env(&[])));
        assert!(!decide(true, &env(&[("NO_COLOR", "1")])));
        assert!(
            decide(true, &env(&[("NO_COLOR", "")])),
            "empty NO_COLOR is unset"
        );
        assert!(!decide(
            true,
            &env(&[("NO_COLOR", "1"), ("CLICOLOR_FORCE", "1")])
        ));
        assert!(decide(false, &env(&[("CLICOLOR_FORCE", "1")])));
        assert!(!decide(false, &env(&[("CLICOLOR_FORCE", "0")])));
        assert!(!decide(true, &env(&[("CLICOLOR", "0")])));
        assert!(decide(
            false,
            &env(&[("CLICOLOR", "0"), ("CLICOLOR_FORCE", "1")])
        ));
        assert!(!decide(true, &env(&[("TERM", "dumb")])));
    }
}
