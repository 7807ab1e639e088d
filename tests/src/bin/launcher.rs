//! The launcher, built inside the test package so its tests can start it.

fn main() {
    yana_launcher::main_entry()
}
