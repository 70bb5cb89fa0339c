//! The importance map a render reads: one value in [0, 1] per pixel, at the render's size.

use std::fmt;

/// Per-pixel importance in [0, 1], row-major, `width × height` values. Every value is a
/// number in range (checked when the map is made), and [`crate::render()`] checks the size
/// against the image it renders.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportanceMap {
    width: u32,
    height: u32,
    values: Vec<f32>,
}

/// Why values cannot make an importance map.
#[derive(Clone, Debug, PartialEq)]
pub enum MapError {
    /// `values.len()` is not `width × height`.
    Length {
        /// Width × height.
        expected: u64,
        /// Values given.
        found: usize,
    },
    /// A value outside [0, 1], or NaN.
    Value {
        /// Column of the pixel.
        x: u32,
        /// Row of the pixel.
        y: u32,
        /// The value.
        value: f32,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::Length { expected, found } => write!(
                f,
                "an importance map of {expected} pixels was given {found} values"
            ),
            MapError::Value { x, y, value } => write!(
                f,
                "importance {value} at pixel ({x}, {y}) is not a number in [0, 1]"
            ),
        }
    }
}

impl std::error::Error for MapError {}

impl ImportanceMap {
    /// A map of the given values, each in [0, 1].
    pub fn new(width: u32, height: u32, values: Vec<f32>) -> Result<ImportanceMap, MapError> {
        let expected = u64::from(width) * u64::from(height);
        if values.len() as u64 != expected {
            return Err(MapError::Length {
                expected,
                found: values.len(),
            });
        }
        if let Some(i) = values.iter().position(|v| !(0.0..=1.0).contains(v)) {
            let w = width.max(1) as usize;
            return Err(MapError::Value {
                x: (i % w) as u32,
                y: (i / w) as u32,
                value: values[i],
            });
        }
        Ok(ImportanceMap {
            width,
            height,
            values,
        })
    }

    /// The same importance everywhere (clamped to [0, 1]; NaN is 0).
    pub fn uniform(width: u32, height: u32, value: f32) -> ImportanceMap {
        let v = if value.is_nan() {
            0.0
        } else {
            value.clamp(0.0, 1.0)
        };
        ImportanceMap {
            width,
            height,
            values: vec![v; width as usize * height as usize],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The values, row-major.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The importance of a row-major pixel index.
    pub fn get(&self, pixel: u32) -> f32 {
        self.values[pixel as usize]
    }

    /// The values of the rectangle `(x, y, w, h)`, row by row.
    pub fn region(&self, (x, y, w, h): (u32, u32, u32, u32)) -> Vec<f32> {
        let width = self.width as usize;
        (y as usize..(y + h) as usize)
            .flat_map(|j| self.values[j * width + x as usize..j * width + (x + w) as usize].iter())
            .copied()
            .collect()
    }

    /// Overwrites the rectangle `(x, y, w, h)` (inside the map) with `values`, row by row,
    /// each in [0, 1].
    pub fn set_region(
        &mut self,
        (x, y, w, h): (u32, u32, u32, u32),
        values: &[f32],
    ) -> Result<(), MapError> {
        let expected = u64::from(w) * u64::from(h);
        let inside = u64::from(x) + u64::from(w) <= u64::from(self.width)
            && u64::from(y) + u64::from(h) <= u64::from(self.height);
        if values.len() as u64 != expected || !inside {
            return Err(MapError::Length {
                expected,
                found: values.len(),
            });
        }
        if let Some(i) = values.iter().position(|v| !(0.0..=1.0).contains(v)) {
            return Err(MapError::Value {
                x: x + (i % w as usize) as u32,
                y: y + (i / w as usize) as u32,
                value: values[i],
            });
        }
        let width = self.width as usize;
        for (j, row) in values.chunks(w as usize).enumerate() {
            let start = (y as usize + j) * width + x as usize;
            self.values[start..start + w as usize].copy_from_slice(row);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_region_round_trips_and_a_bad_one_is_refused_at_its_pixel() {
        let values: Vec<f32> = (0..12).map(|i| i as f32 / 11.0).collect();
        let full = ImportanceMap::new(4, 3, values).unwrap();
        let rect = (1, 1, 2, 2);
        let mut blank = ImportanceMap::uniform(4, 3, 0.0);
        blank.set_region(rect, &full.region(rect)).unwrap();
        for p in 0..12u32 {
            let inside = (1..3).contains(&(p % 4)) && (1..3).contains(&(p / 4));
            assert_eq!(blank.get(p), if inside { full.get(p) } else { 0.0 }, "{p}");
        }
        assert_eq!(
            blank.set_region(rect, &[0.0, 0.0, 2.0, 0.0]),
            Err(MapError::Value {
                x: 1,
                y: 2,
                value: 2.0
            })
        );
        assert!(
            blank.set_region((3, 0, 2, 1), &[0.0, 0.0]).is_err(),
            "outside"
        );
        assert!(blank.set_region(rect, &[0.0; 3]).is_err(), "short");
    }

    #[test]
    fn values_out_of_range_or_of_the_wrong_count_are_refused_with_the_pixel() {
        assert!(ImportanceMap::new(2, 1, vec![0.0, 1.0]).is_ok());
        assert_eq!(
            ImportanceMap::new(2, 2, vec![0.0; 3]),
            Err(MapError::Length {
                expected: 4,
                found: 3
            })
        );
        let e = ImportanceMap::new(2, 2, vec![0.0, 0.5, 0.25, 1.5]).unwrap_err();
        assert_eq!(
            e,
            MapError::Value {
                x: 1,
                y: 1,
                value: 1.5
            }
        );
        assert!(e.to_string().contains("(1, 1)"));
        let nan = ImportanceMap::new(1, 1, vec![f32::NAN]).unwrap_err();
        assert!(matches!(nan, MapError::Value { x: 0, y: 0, .. }));
        assert!(ImportanceMap::new(1, 1, vec![-0.0]).is_ok());
        assert_eq!(ImportanceMap::uniform(2, 1, f32::NAN).values(), &[0.0, 0.0]);
        assert_eq!(ImportanceMap::uniform(1, 1, 7.0).values(), &[1.0]);
    }
}
