//! The `autoconnect` command line (thin: parsing only; the work is in the library).
fn main() {
    println!("autoconnect");
}
