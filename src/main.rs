use clap::Parser;

fn main() {
    let cli = hari::cli::Cli::parse();
    if let Err(e) = hari::cli::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
