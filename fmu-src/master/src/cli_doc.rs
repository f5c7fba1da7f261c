//! The `hev` command reference (docs/cli-reference.md), rendered from the clap definitions so
//! that it is never typed twice: every command's usage, its arguments and options with their
//! value names, possible values, defaults and help. A test of `src/main.rs` keeps the committed
//! page current (`FMI_BLESS=1` rewrites it).

use std::fmt::Write as _;

/// The reference page of `cmd` (the whole command line, its subcommands each in a section).
/// A default computed at run time (a folder found beside the executable, the machine's cores)
/// is marked `hide_default_value` in the definitions and its help says it: the page is the
/// same on every machine.
pub fn markdown(mut cmd: clap::Command, intro: &str) -> String {
    cmd.build();
    let name = cmd.get_name().to_owned();
    let mut page = format!("# The {name} command: reference\n\n{intro}\n");
    section(&mut page, &mut cmd, &name);
    page
}

fn section(page: &mut String, cmd: &mut clap::Command, path: &str) {
    let _ = write!(page, "\n## {path}\n\n");
    let about = cmd.get_long_about().or_else(|| cmd.get_about()).map(ToString::to_string).unwrap_or_default();
    if !about.is_empty() {
        let _ = write!(page, "{}\n\n", text(&about));
    }
    let usage = cmd.render_usage().to_string();
    let _ = write!(page, "```text\n{}\n```\n", usage.trim_end());
    if let Some(after) = cmd.get_after_long_help().or_else(|| cmd.get_after_help()) {
        let _ = write!(page, "\n{}\n", text(&after.to_string()));
    }
    let args: Vec<String> = cmd.get_arguments().filter(|a| !a.is_hide_set() && !matches!(a.get_id().as_str(), "help" | "version")).map(argument).collect();
    if !args.is_empty() {
        page.push('\n');
        for a in args {
            let _ = writeln!(page, "- {a}");
        }
    }
    let subs: Vec<String> = cmd.get_subcommands().filter(|s| !s.is_hide_set() && s.get_name() != "help").map(|s| s.get_name().to_owned()).collect();
    if !subs.is_empty() {
        page.push_str("\nCommands:\n\n");
        for s in &subs {
            let about = cmd.find_subcommand(s).and_then(|c| c.get_about()).map(ToString::to_string).unwrap_or_default();
            let _ = writeln!(page, "- [`{s}`](#{}): {}", anchor(&format!("{path} {s}")), text(&about));
        }
    }
    for s in subs {
        if let Some(sub) = cmd.find_subcommand_mut(&s) {
            section(page, sub, &format!("{path} {s}"));
        }
    }
}

/// One argument as a list item: how it is written, then what clap knows of its values, then
/// its help.
fn argument(a: &clap::Arg) -> String {
    let takes_value = a.get_action().takes_values();
    let names: Vec<String> = match a.get_value_names() {
        Some(v) => v.iter().map(ToString::to_string).collect(),
        None => vec![a.get_id().to_string()],
    };
    let value = names.iter().map(|n| format!("<{n}>")).collect::<Vec<_>>().join(" ");
    let spelled = match (a.get_long(), a.get_short()) {
        (Some(l), Some(s)) => format!("-{s}, --{l}"),
        (Some(l), None) => format!("--{l}"),
        (None, Some(s)) => format!("-{s}"),
        (None, None) => String::new(),
    };
    let head = match (spelled.is_empty(), takes_value) {
        (true, _) => value,
        (false, true) => format!("{spelled} {value}"),
        (false, false) => spelled,
    };
    let mut facts = Vec::new();
    if a.is_required_set() {
        facts.push("required".to_owned());
    }
    if matches!(a.get_action(), clap::ArgAction::Append) {
        facts.push("repeatable".to_owned());
    }
    if let Some(d) = a.get_value_delimiter() {
        facts.push(format!("separated by `{d}`"));
    }
    let possible: Vec<String> = a.get_possible_values().iter().filter(|p| !p.is_hide_set()).map(|p| format!("`{}`", p.get_name())).collect();
    if takes_value && !possible.is_empty() {
        facts.push(format!("one of {}", possible.join(", ")));
    }
    let defaults: Vec<String> = a.get_default_values().iter().map(|d| d.to_string_lossy().into_owned()).collect();
    if takes_value && !defaults.is_empty() && !a.is_hide_default_value_set() {
        facts.push(format!("default `{}`", defaults.join(&a.get_value_delimiter().unwrap_or(' ').to_string())));
    }
    let help = a.get_long_help().or_else(|| a.get_help()).map(ToString::to_string).unwrap_or_default();
    let facts = if facts.is_empty() { String::new() } else { format!(" ({})", facts.join("; ")) };
    format!("`{head}`{facts}: {}", text(&help).replace('\n', "\n  "))
}

/// Help text as Markdown: what HTML would take as a tag (`runs/<run_id>/`) escaped; the
/// backquoted code of the help kept as code.
fn text(help: &str) -> String {
    help.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The anchor MkDocs gives a heading: lower case, spaces as dashes.
fn anchor(heading: &str) -> String {
    heading.to_lowercase().replace(' ', "-")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every option's value name, possible values, default and help reach the page; a hidden
    /// default and a hidden option do not, and an HTML-looking help is escaped.
    #[test]
    fn an_option_is_rendered_with_what_clap_knows_of_it() {
        let cmd = clap::Command::new("tool").about("A tool").subcommand(
            clap::Command::new("go")
                .about("Go somewhere")
                .arg(clap::Arg::new("out").long("out").value_name("DIR").required(true).help("Into DIR/<id>/"))
                .arg(clap::Arg::new("mode").long("mode").value_parser(["fast", "slow"]).default_value("fast").help("How"))
                .arg(clap::Arg::new("dir").long("dir").default_value("/machine/path").hide_default_value(true).help("Where (default: found)"))
                .arg(clap::Arg::new("set").long("set").action(clap::ArgAction::Append).help("Overrides"))
                .arg(clap::Arg::new("quiet").long("quiet").action(clap::ArgAction::SetTrue).help("Say less"))
                .arg(clap::Arg::new("secret").long("secret").hide(true)),
        );
        let page = markdown(cmd, "Intro.");
        assert!(page.starts_with("# The tool command: reference\n\nIntro.\n\n## tool\n\nA tool\n\n```text\nUsage: tool [COMMAND]\n```\n"), "{page}");
        assert!(page.contains("- [`go`](#tool-go): Go somewhere\n"), "{page}");
        assert!(page.contains("## tool go\n\nGo somewhere\n\n```text\nUsage: tool go [OPTIONS] --out <DIR>\n```\n"), "{page}");
        assert!(page.contains("- `--out <DIR>` (required): Into DIR/&lt;id&gt;/\n"), "{page}");
        assert!(page.contains("- `--mode <mode>` (one of `fast`, `slow`; default `fast`): How\n"), "{page}");
        assert!(page.contains("- `--dir <dir>`: Where (default: found)\n"), "{page}");
        assert!(page.contains("- `--set <set>` (repeatable): Overrides\n"), "{page}");
        assert!(page.contains("- `--quiet`: Say less\n"), "{page}");
        assert!(!page.contains("/machine/path") && !page.contains("secret"), "{page}");
    }
}
