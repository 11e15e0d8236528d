//! Command-line behaviour common to all commands.

use crate::common::fglc;

#[test]
fn usage_error_exits_2() {
    let out = fglc(&["no-such-command"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn help_lists_every_command() {
    let out = fglc(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for cmd in ["build", "optimize", "cell", "check", "ir", "verify", "fmt"] {
        assert!(text.contains(cmd), "help lacks `{cmd}`:\n{text}");
    }
}
