fn main() {
    std::process::exit(powder::cli::main());
}
