//! Handles for everything the universe owns: a generational slotmap key tagged with the id of the universe that
//! made it, so a handle of one universe is refused by another ([`SceneGraphError::StaleHandle`]) instead of
//! addressing one of its objects.
//!
//! [`SceneGraphError::StaleHandle`]: crate::SceneGraphError::StaleHandle

use std::marker::PhantomData;
use std::ops::{Index, IndexMut};

use slotmap::{SecondaryMap, SlotMap};

mod keys {
    slotmap::new_key_type! {
        pub struct NodeKey;
        pub struct GeometryKey;
        pub struct AppearanceKey;
        pub struct LocaleKey;
        pub struct ViewKey;
    }
}

/// A handle type: a slotmap key and the universe's id.
pub(crate) trait Handle: Copy {
    type Key: slotmap::Key;
    fn from_parts(key: Self::Key, universe: u64) -> Self;
    fn key(self) -> Self::Key;
    fn universe(self) -> u64;
}

macro_rules! handle {
    ($(#[$doc:meta])* $name:ident, $key:ident) => {
        $(#[$doc])*
        ///
        /// The default handle addresses nothing in any universe.
        #[derive(Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name {
            key: keys::$key,
            universe: u64,
        }

        impl Handle for $name {
            type Key = keys::$key;
            fn from_parts(key: Self::Key, universe: u64) -> Self {
                Self { key, universe }
            }
            fn key(self) -> Self::Key {
                self.key
            }
            fn universe(self) -> u64 {
                self.universe
            }
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}({:?}@{})", stringify!($name), slotmap::Key::data(&self.key), self.universe)
            }
        }
    };
}

handle!(
    /// A node of the scene graph.
    NodeId,
    NodeKey
);
handle!(
    /// A geometry array.
    GeometryId,
    GeometryKey
);
handle!(
    /// An appearance.
    AppearanceId,
    AppearanceKey
);
handle!(
    /// A locale of the universe.
    LocaleId,
    LocaleKey
);
handle!(
    /// A view.
    ViewId,
    ViewKey
);

/// A slot map whose handles carry the owning universe's id; a handle of another universe is absent.
#[derive(Clone, Debug)]
pub(crate) struct Arena<H: Handle, V> {
    map: SlotMap<H::Key, V>,
    universe: u64,
}

impl<H: Handle, V> Arena<H, V> {
    pub(crate) fn new(universe: u64) -> Self {
        Self { map: SlotMap::with_key(), universe }
    }

    fn mine(&self, h: H) -> bool {
        h.universe() == self.universe
    }

    pub(crate) fn insert(&mut self, v: V) -> H {
        H::from_parts(self.map.insert(v), self.universe)
    }

    pub(crate) fn get(&self, h: H) -> Option<&V> {
        if self.mine(h) { self.map.get(h.key()) } else { None }
    }

    pub(crate) fn get_mut(&mut self, h: H) -> Option<&mut V> {
        if self.mine(h) { self.map.get_mut(h.key()) } else { None }
    }

    pub(crate) fn contains_key(&self, h: H) -> bool {
        self.mine(h) && self.map.contains_key(h.key())
    }

    pub(crate) fn remove(&mut self, h: H) -> Option<V> {
        if self.mine(h) { self.map.remove(h.key()) } else { None }
    }

    pub(crate) fn len(&self) -> usize {
        self.map.len()
    }

    pub(crate) fn iter(&self) -> impl Iterator<Item = (H, &V)> {
        let u = self.universe;
        self.map.iter().map(move |(k, v)| (H::from_parts(k, u), v))
    }

    pub(crate) fn values(&self) -> impl Iterator<Item = &V> {
        self.map.values()
    }
}

/// Internal indexing, for handles already checked: panics on a stale or foreign handle, as a slot map does.
impl<H: Handle, V> Index<H> for Arena<H, V> {
    type Output = V;
    fn index(&self, h: H) -> &V {
        self.get(h).expect("a checked handle of this universe")
    }
}

impl<H: Handle, V> IndexMut<H> for Arena<H, V> {
    fn index_mut(&mut self, h: H) -> &mut V {
        self.get_mut(h).expect("a checked handle of this universe")
    }
}

/// A secondary map over an [`Arena`]'s handles, refusing those of another universe alike.
#[derive(Clone, Debug)]
pub(crate) struct SecondaryArena<H: Handle, V> {
    map: SecondaryMap<H::Key, V>,
    universe: u64,
}

impl<H: Handle, V> SecondaryArena<H, V> {
    pub(crate) fn new(universe: u64) -> Self {
        Self { map: SecondaryMap::new(), universe }
    }

    fn mine(&self, h: H) -> bool {
        h.universe() == self.universe
    }

    pub(crate) fn insert(&mut self, h: H, v: V) -> Option<V> {
        if self.mine(h) { self.map.insert(h.key(), v) } else { None }
    }

    pub(crate) fn get(&self, h: H) -> Option<&V> {
        if self.mine(h) { self.map.get(h.key()) } else { None }
    }

    pub(crate) fn get_mut(&mut self, h: H) -> Option<&mut V> {
        if self.mine(h) { self.map.get_mut(h.key()) } else { None }
    }

    pub(crate) fn remove(&mut self, h: H) -> Option<V> {
        if self.mine(h) { self.map.remove(h.key()) } else { None }
    }
}

impl<H: Handle, V> Index<H> for SecondaryArena<H, V> {
    type Output = V;
    fn index(&self, h: H) -> &V {
        self.get(h).expect("a checked handle of this universe")
    }
}

impl<H: Handle, V> IndexMut<H> for SecondaryArena<H, V> {
    fn index_mut(&mut self, h: H) -> &mut V {
        self.get_mut(h).expect("a checked handle of this universe")
    }
}

/// Iterates an arena's entries with tagged handles.
pub(crate) struct Tagged<I, H> {
    inner: I,
    universe: u64,
    handle: PhantomData<H>,
}

impl<'a, H: Handle, V: 'a, I: Iterator<Item = (H::Key, &'a V)>> Iterator for Tagged<I, H> {
    type Item = (H, &'a V);
    fn next(&mut self) -> Option<Self::Item> {
        let u = self.universe;
        self.inner.next().map(|(k, v)| (H::from_parts(k, u), v))
    }
}

impl<'a, H: Handle, V: 'a> IntoIterator for &'a Arena<H, V> {
    type Item = (H, &'a V);
    type IntoIter = Tagged<slotmap::basic::Iter<'a, H::Key, V>, H>;
    fn into_iter(self) -> Self::IntoIter {
        Tagged { inner: self.map.iter(), universe: self.universe, handle: PhantomData }
    }
}

impl<'a, H: Handle, V: 'a> IntoIterator for &'a SecondaryArena<H, V> {
    type Item = (H, &'a V);
    type IntoIter = Tagged<slotmap::secondary::Iter<'a, H::Key, V>, H>;
    fn into_iter(self) -> Self::IntoIter {
        Tagged { inner: self.map.iter(), universe: self.universe, handle: PhantomData }
    }
}
