//! FAP numbers and one frame of FAP values.

use std::fmt;

/// Number of MPEG-4 facial animation parameters (FAP 1 to FAP 68).
pub const FAP_COUNT: usize = 68;

/// A 1-based MPEG-4 FAP number, always in `1..=68`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct FapId(u8);

impl FapId {
    /// FAP 1, the high-level viseme parameter.
    pub const VISEME: FapId = FapId(1);
    /// FAP 2, the high-level expression parameter.
    pub const EXPRESSION: FapId = FapId(2);

    /// The FAP with this 1-based number, or `None` outside `1..=68`.
    pub const fn new(number: u32) -> Option<FapId> {
        if number >= 1 && number <= FAP_COUNT as u32 {
            Some(FapId(number as u8))
        } else {
            None
        }
    }

    /// The FAP stored at this 0-based index (index 0 is FAP 1), as Xface's `.fdp` files and
    /// frame vectors count them.
    pub const fn from_index(index: usize) -> Option<FapId> {
        if index < FAP_COUNT {
            Some(FapId(index as u8 + 1))
        } else {
            None
        }
    }

    /// The 1-based FAP number.
    pub const fn number(self) -> u8 {
        self.0
    }

    /// The 0-based index into a frame (`number - 1`).
    pub const fn index(self) -> usize {
        self.0 as usize - 1
    }

    /// True for FAP 1 and FAP 2, which select visemes and expressions instead of moving a
    /// feature point.
    pub const fn is_high_level(self) -> bool {
        self.0 <= 2
    }

    /// All 68 FAPs in order.
    pub fn all() -> impl Iterator<Item = FapId> {
        (1..=FAP_COUNT as u8).map(FapId)
    }
}

impl fmt::Display for FapId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "FAP {}", self.0)
    }
}

/// FAP 1 (viseme): two of the 14 MPEG-4 visemes and how to blend them.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default)]
pub struct Viseme {
    /// First viseme, `0..=14` (0 is none).
    pub select1: u8,
    /// Second viseme, `0..=14`.
    pub select2: u8,
    /// Blend factor, `0..=63`, the weight of `select1` in 63rds: ISO/IEC 14496-2 gives the
    /// viseme as `select1·blend/63 + select2·(1 − blend/63)`, so 63 is all `select1`.
    pub blend: u8,
    /// The `viseme_def` flag: this frame defines the viseme for later use.
    pub define: bool,
}

/// FAP 2 (expression): up to two of the six MPEG-4 expressions with intensities.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default)]
pub struct Expression {
    /// First expression, `0..=6` (0 is neutral).
    pub select1: u8,
    /// Intensity of the first expression, `0..=63`.
    pub intensity1: u8,
    /// Second expression, `0..=6`.
    pub select2: u8,
    /// Intensity of the second expression, `0..=63`.
    pub intensity2: u8,
    /// The `init_face` flag: the neutral face may be modified before applying the expression.
    pub init_face: bool,
    /// The `expression_def` flag: this frame defines the expression for later use.
    pub define: bool,
}

impl Viseme {
    /// Its fields in the order a FAP file writes them: `[select1, select2, blend, define]`.
    pub fn fields(&self) -> [u8; 4] {
        [
            self.select1,
            self.select2,
            self.blend,
            u8::from(self.define),
        ]
    }

    /// The viseme of [`Viseme::fields`] (a non-zero `define` sets the flag); the ranges are
    /// the reader's to check.
    pub fn from_fields([select1, select2, blend, define]: [u8; 4]) -> Viseme {
        Viseme {
            select1,
            select2,
            blend,
            define: define != 0,
        }
    }
}

impl Expression {
    /// Its fields in the order a FAP file writes them: `[select1, intensity1, select2,
    /// intensity2, init_face, define]`.
    pub fn fields(&self) -> [u8; 6] {
        [
            self.select1,
            self.intensity1,
            self.select2,
            self.intensity2,
            u8::from(self.init_face),
            u8::from(self.define),
        ]
    }

    /// The expression of [`Expression::fields`] (a non-zero flag sets it); the ranges are the
    /// reader's to check.
    pub fn from_fields(
        [select1, intensity1, select2, intensity2, init_face, define]: [u8; 6],
    ) -> Expression {
        Expression {
            select1,
            intensity1,
            select2,
            intensity2,
            init_face: init_face != 0,
            define: define != 0,
        }
    }
}

/// The FAP values of one frame, with a presence mask.
///
/// Low-level FAPs (3 to 68) carry a value in their own FAP unit (a FAPU fraction of 1/1024, or
/// 1e-5 rad for rotations). FAP 1 and FAP 2 carry structured values instead. A FAP that is not
/// present is not the same as a FAP with value 0: sources decide whether an absent FAP holds its
/// previous value or returns to neutral.
#[derive(Clone, PartialEq, Debug)]
pub struct FapFrame {
    values: [f32; FAP_COUNT],
    present: [bool; FAP_COUNT],
    viseme: Option<Viseme>,
    expression: Option<Expression>,
}

impl Default for FapFrame {
    fn default() -> Self {
        FapFrame {
            values: [0.0; FAP_COUNT],
            present: [false; FAP_COUNT],
            viseme: None,
            expression: None,
        }
    }
}

impl FapFrame {
    /// An empty frame: no FAP present.
    pub fn new() -> FapFrame {
        FapFrame::default()
    }

    /// The value of a low-level FAP, or `None` when it is absent or high-level.
    #[inline]
    pub fn get(&self, fap: FapId) -> Option<f32> {
        (self.present[fap.index()] && !fap.is_high_level()).then(|| self.values[fap.index()])
    }

    /// The value of a FAP, 0 when absent.
    #[inline]
    pub fn value_or_zero(&self, fap: FapId) -> f32 {
        self.get(fap).unwrap_or(0.0)
    }

    /// Sets a low-level FAP. Setting FAP 1 or FAP 2 this way is ignored: use
    /// [`FapFrame::set_viseme`] and [`FapFrame::set_expression`].
    pub fn set(&mut self, fap: FapId, value: f32) {
        if !fap.is_high_level() {
            self.values[fap.index()] = value;
            self.present[fap.index()] = true;
        }
    }

    /// Removes a FAP from the frame.
    pub fn remove(&mut self, fap: FapId) {
        self.values[fap.index()] = 0.0;
        self.present[fap.index()] = false;
        match fap {
            FapId::VISEME => self.viseme = None,
            FapId::EXPRESSION => self.expression = None,
            _ => {}
        }
    }

    /// Whether the FAP is present in this frame (FAP 1 and 2 included).
    pub fn is_present(&self, fap: FapId) -> bool {
        self.present[fap.index()]
    }

    /// The FAP 1 viseme, when present.
    pub fn viseme(&self) -> Option<Viseme> {
        self.viseme
    }

    /// Sets or clears FAP 1.
    pub fn set_viseme(&mut self, viseme: Option<Viseme>) {
        self.viseme = viseme;
        self.present[FapId::VISEME.index()] = viseme.is_some();
    }

    /// The FAP 2 expression, when present.
    pub fn expression(&self) -> Option<Expression> {
        self.expression
    }

    /// Sets or clears FAP 2.
    pub fn set_expression(&mut self, expression: Option<Expression>) {
        self.expression = expression;
        self.present[FapId::EXPRESSION.index()] = expression.is_some();
    }

    /// The present low-level FAPs with their values, in FAP order.
    pub fn low_level(&self) -> impl Iterator<Item = (FapId, f32)> + '_ {
        FapId::all().filter_map(|fap| self.get(fap).map(|value| (fap, value)))
    }

    /// Number of FAPs present, FAP 1 and FAP 2 included.
    pub fn present_count(&self) -> usize {
        self.present.iter().filter(|&&p| p).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fap_numbers_and_indices_agree() {
        let open_jaw = FapId::new(3).unwrap();
        assert_eq!(open_jaw.index(), 2);
        assert_eq!(FapId::from_index(2), Some(open_jaw));
        assert_eq!(FapId::new(0), None);
        assert_eq!(FapId::new(69), None);
        assert_eq!(FapId::from_index(68), None);
        assert_eq!(FapId::all().count(), FAP_COUNT);
        assert_eq!(open_jaw.to_string(), "FAP 3");
    }

    #[test]
    fn absent_is_not_zero() {
        let mut frame = FapFrame::new();
        let fap = FapId::new(31).unwrap();
        assert_eq!(frame.get(fap), None);
        frame.set(fap, 0.0);
        assert_eq!(frame.get(fap), Some(0.0));
        frame.remove(fap);
        assert!(!frame.is_present(fap));
    }

    #[test]
    fn high_level_faps_are_structured() {
        let mut frame = FapFrame::new();
        frame.set(FapId::VISEME, 5.0);
        assert!(!frame.is_present(FapId::VISEME));
        frame.set_viseme(Some(Viseme {
            select1: 1,
            select2: 10,
            blend: 32,
            define: false,
        }));
        assert!(frame.is_present(FapId::VISEME));
        assert_eq!(frame.get(FapId::VISEME), None);
        assert_eq!(frame.viseme().map(|v| v.blend), Some(32));
        frame.remove(FapId::VISEME);
        assert_eq!(frame.viseme(), None);
        assert_eq!(frame.present_count(), 0);
    }
}
