use std::path::PathBuf;
use hari::han::mp3d::*;

fn data_dir() -> Option<PathBuf> {
    let a = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/mp3d");
    let b = PathBuf::from("/work/shared/data/mp3d");
    [a, b].into_iter().find(|p| p.join("connectivity").is_dir())
}

#[test]
fn explore() {
    let dir = data_dir().unwrap();
    for sign in [1.0, -1.0] {
        let t = std::time::Instant::now();
        let opts = PublicOptions { heading_sign: sign, ..Default::default() };
        let (h, r) = load_public_with(&dir, None, &opts).unwrap();
        println!("sign {sign} {} houses {:?} residual {:.3}", h.len(), t.elapsed(), r.mean_ray_residual());
        println!("{r:#?}");
    }
}
