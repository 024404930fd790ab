//! Keys of the contact history: a body pair or a wall and a body, packed in one u64 so that
//! the history sorts and searches as plain integers.

/// Key of a body–body contact (i < j) in the contact history.
pub fn pair_key(i: u32, j: u32) -> u64 {
    ((i as u64) << 32) | j as u64
}
/// Key of body i's contact with wall w in the contact history (top bit set).
pub fn wall_key(w: usize, i: u32) -> u64 {
    (1u64 << 63) | ((w as u64) << 32) | i as u64
}

/// Who a contact-history key joins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKey {
    /// Bodies i < j.
    Pair(u32, u32),
    /// Wall w and body i.
    Wall(usize, u32),
}

impl ContactKey {
    /// Decode a key of [`pair_key`] or [`wall_key`].
    pub fn of(key: u64) -> Self {
        if key >> 63 == 1 {
            ContactKey::Wall(((key >> 32) & 0x7fff_ffff) as usize, key as u32)
        } else {
            ContactKey::Pair((key >> 32) as u32, key as u32)
        }
    }
}
