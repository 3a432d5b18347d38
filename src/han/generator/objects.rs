//! Objects: drawn per room by category weight × room affinity (plus the room type's signature
//! objects) and placed inside the room at the category's height.

use rand::Rng;
use rand_pcg::Pcg64;

use super::builder::{Builder, uni};
use crate::han::house::Object;
use crate::han::vocabulary::Vocabulary;

/// Per-room-type cumulative category weights (weight × affinity).
pub(super) struct Sampler {
    pub(super) cum: Vec<Vec<f32>>,
}

impl Sampler {
    pub(super) fn new(vocab: &Vocabulary) -> Self {
        let cum = (0..vocab.room_types.len())
            .map(|r| {
                let mut acc = 0.0;
                vocab
                    .categories
                    .iter()
                    .map(|c| {
                        acc += c.weight.max(0.0)
                            * c.room_affinity.get(r).copied().unwrap_or(1.0).max(0.0);
                        acc
                    })
                    .collect()
            })
            .collect();
        Sampler { cum }
    }

    pub(super) fn draw(&self, room_type: usize, rng: &mut Pcg64) -> Option<usize> {
        let cum = self.cum.get(room_type)?;
        let total = *cum.last()?;
        if total <= 0.0 {
            return None;
        }
        let u = rng.random::<f32>() * total;
        Some(cum.partition_point(|&c| c <= u).min(cum.len() - 1))
    }
}

/// Signature objects of a room type, each placed with [`GeneratorConfig::anchor_prob`].
pub(super) fn anchors(name: &str) -> &'static [&'static str] {
    match name {
        "kitchen" => &["stove", "refrigerator", "sink", "kitchen cabinet"],
        "bathroom" => &["toilet", "sink", "mirror", "bathtub"],
        "toilet" => &["toilet", "sink"],
        "bedroom" => &["bed", "nightstand", "lamp"],
        "living room" => &["couch", "coffee table", "tv"],
        "familyroom" => &["couch", "tv"],
        "tv" => &["tv", "couch"],
        "dining room" => &["dining table", "dining chair"],
        "office" => &["desk", "office chair"],
        "laundryroom" => &["washing machine", "clothes dryer"],
        "garage" => &["garage door", "car"],
        "closet" => &["clothes"],
        "stairs" => &["stair", "railing"],
        "workout" => &["treadmill"],
        "rec" => &["pool table"],
        "bar" => &["bar", "bar stool"],
        "spa" => &["jacuzzi"],
        "library" => &["bookshelf"],
        "entryway" => &["doormat"],
        "porch" => &["bench"],
        _ => &[],
    }
}

impl Builder<'_> {
    pub(super) fn place_objects(&mut self, sampler: &Sampler, rng: &mut Pcg64) {
        let cfg = self.cfg;
        for (r, room) in self.rooms.iter().enumerate() {
            let rect = room.rect;
            let name = self
                .vocab
                .room_types
                .get(room.ty)
                .map(|t| t.name.as_str())
                .unwrap_or("");
            let target = (rect.area() * cfg.object_density * uni(rng, 0.7, 1.3))
                .round()
                .max(1.0) as usize;
            let mut picks: Vec<usize> = Vec::with_capacity(target + 4);
            for a in anchors(name) {
                if let Some(c) = self.vocab.category(a)
                    && rng.random::<f32>() < cfg.anchor_prob
                {
                    picks.push(c);
                }
            }
            while picks.len() < target {
                match sampler.draw(room.ty, rng) {
                    Some(c) => picks.push(c),
                    None => break,
                }
            }
            for c in picks {
                let cat = &self.vocab.categories[c];
                let hz = uni(rng, cat.height[0], cat.height[1].max(cat.height[0]));
                let m = 0.3f32.min(rect.w() / 4.0).min(rect.h() / 4.0);
                let (x, y) = if (1.1..2.3).contains(&cat.height[0]) {
                    // Wall-mounted: against one of the four walls.
                    let off = uni(rng, 0.05, 0.2).min(rect.w() / 2.0).min(rect.h() / 2.0);
                    match rng.random_range(0..4) {
                        0 => (uni(rng, rect.x0 + m, rect.x1 - m), rect.y0 + off),
                        1 => (uni(rng, rect.x0 + m, rect.x1 - m), rect.y1 - off),
                        2 => (rect.x0 + off, uni(rng, rect.y0 + m, rect.y1 - m)),
                        _ => (rect.x1 - off, uni(rng, rect.y0 + m, rect.y1 - m)),
                    }
                } else {
                    (
                        uni(rng, rect.x0 + m, rect.x1 - m),
                        uni(rng, rect.y0 + m, rect.y1 - m),
                    )
                };
                self.objects.push(Object {
                    name: cat.name.clone(),
                    pos: [x, y, room.floor_z + hz],
                    room: Some(r as u32),
                });
            }
        }
    }
}
