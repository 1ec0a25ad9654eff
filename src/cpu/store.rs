//! Mirror of `shaders/store.wgsl`: a chunk's photons and links placed from slot `base` in the
//! order of its grid's `sorted`, each link's `prev` following its photon.

use crate::model::layout::{Photon, PhotonLink, NONE};

/// The chunk (`photons`, `links`) in grid order, links made absolute from `base`.
pub fn place(
    sorted: &[u32],
    photons: &[Photon],
    links: &[PhotonLink],
    base: u32,
) -> (Vec<Photon>, Vec<PhotonLink>) {
    let mut rank = vec![0u32; photons.len()];
    for (k, &i) in sorted.iter().enumerate() {
        rank[i as usize] = k as u32;
    }
    let placed = sorted.iter().map(|&i| photons[i as usize]).collect();
    let placed_links = sorted
        .iter()
        .map(|&i| {
            let mut l = links[i as usize];
            if l.prev != NONE {
                l.prev = base + rank[l.prev as usize];
            }
            l
        })
        .collect();
    (placed, placed_links)
}
