//! A house's floors, found from its viewpoints' heights.

/// Floors of a house from its viewpoints' heights: the camera heights where many viewpoints lie
/// (at least max(4, 8 %) of them within ±0.35 m) are the floor levels, at least 1.8 m apart,
/// densest first, each at the median height of the viewpoints around it; every viewpoint
/// (stairs included) belongs to the nearest level. Returns the
/// levels' heights, ascending, and each viewpoint's floor index into them.
pub fn floors(z: &[f32]) -> (Vec<f32>, Vec<usize>) {
    const WINDOW: f32 = 0.35;
    const SEPARATION: f32 = 1.8;
    let n = z.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let density: Vec<usize> = z
        .iter()
        .map(|&a| z.iter().filter(|&&b| (a - b).abs() <= WINDOW).count())
        .collect();
    let min_density = 4usize.max((0.08 * n as f64).ceil() as usize);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| density[b].cmp(&density[a]).then(z[a].total_cmp(&z[b])));
    let mut levels: Vec<f32> = Vec::new();
    for i in order {
        if density[i] < min_density && !levels.is_empty() {
            break;
        }
        if levels.iter().all(|&c| (z[i] - c).abs() >= SEPARATION) {
            // The level's height: the median of the viewpoints around it.
            let mut near: Vec<f32> = z
                .iter()
                .copied()
                .filter(|&b| (z[i] - b).abs() <= WINDOW)
                .collect();
            near.sort_by(f32::total_cmp);
            levels.push(near[near.len() / 2]);
        }
    }
    levels.sort_by(f32::total_cmp);
    let floor = z
        .iter()
        .map(|&v| {
            (0..levels.len())
                .min_by(|&a, &b| (v - levels[a]).abs().total_cmp(&(v - levels[b]).abs()))
                .expect("at least one level")
        })
        .collect();
    (levels, floor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floors_group_heights_and_stairs_join_the_nearest() {
        // Two floors of 10 viewpoints at 1.5 m and 4.5 m, and a staircase between them.
        let mut z: Vec<f32> = (0..10).map(|i| 1.5 + 0.01 * i as f32).collect();
        z.extend((0..10).map(|i| 4.5 - 0.01 * i as f32));
        z.extend([2.2, 3.2, 3.8]);
        let (levels, floor) = floors(&z);
        assert_eq!(levels.len(), 2, "{levels:?}");
        assert!(floor[..10].iter().all(|&f| f == 0));
        assert!(floor[10..20].iter().all(|&f| f == 1));
        assert_eq!(&floor[20..], &[0, 1, 1]);
        // One floor with a sunken room (0.6 m lower) stays one floor.
        let z: Vec<f32> = (0..20).map(|i| if i < 5 { 0.9 } else { 1.5 }).collect();
        assert_eq!(floors(&z).0.len(), 1);
        assert_eq!(floors(&[]).0.len(), 0);
        assert_eq!(floors(&[1.0]).1, vec![0]);
    }
}
