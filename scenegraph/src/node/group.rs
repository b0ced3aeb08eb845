//! Group node data: Switch's child selection and OrderedGroup's order.

/// Which children of a Switch are drawn (Java3D `CHILD_NONE`, `CHILD_ALL`, an index, or `CHILD_MASK`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WhichChild {
    /// No child (Java3D's default).
    None,
    /// Every child.
    All,
    /// The child at this index (none where the index is past the last child).
    Index(usize),
    /// The children whose bit is set; children past the mask's end are off.
    Mask(Vec<bool>),
}

impl WhichChild {
    /// Whether child `i` is selected.
    pub fn selects(&self, i: usize) -> bool {
        match self {
            WhichChild::None => false,
            WhichChild::All => true,
            WhichChild::Index(k) => *k == i,
            WhichChild::Mask(m) => m.get(i).copied().unwrap_or(false),
        }
    }
}
