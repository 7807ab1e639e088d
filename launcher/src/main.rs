//! `launcher`: yana's one command. Thin: parse, run, report errors with their causes.

fn main() {
    yana_launcher::main_entry()
}
