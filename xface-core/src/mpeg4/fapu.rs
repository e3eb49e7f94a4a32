//! Facial animation parameter units (FAPU).
//!
//! A FAPU is a distance on the neutral face divided by 1024; a FAP value of 1024 in that unit
//! moves a feature point by the whole distance. Rotations use the angle unit AU = 1e-5 rad.

use serde::{Deserialize, Serialize};

use super::feature_points::FeaturePointId;

/// The angle unit of rotational FAPs, in radians.
pub const ANGLE_UNIT: f32 = 1e-5;

/// The unit a FAP value is expressed in.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum FapUnit {
    /// Eye separation, ES0/1024.
    Es,
    /// Iris diameter, IRISD0/1024.
    Irisd,
    /// Eye–nose separation, ENS0/1024.
    Ens,
    /// Mouth–nose separation, MNS0/1024.
    Mns,
    /// Mouth width, MW0/1024.
    Mw,
    /// Angle unit, 1e-5 rad.
    Au,
}

impl FapUnit {
    /// The standard's abbreviation: `ES`, `IRISD`, `ENS`, `MNS`, `MW` or `AU`.
    pub fn name(self) -> &'static str {
        match self {
            FapUnit::Es => "ES",
            FapUnit::Irisd => "IRISD",
            FapUnit::Ens => "ENS",
            FapUnit::Mns => "MNS",
            FapUnit::Mw => "MW",
            FapUnit::Au => "AU",
        }
    }
}

/// The five FAPU distances of a neutral face (ES0, IRISD0, ENS0, MNS0, MW0), in mesh units.
#[derive(Clone, Copy, PartialEq, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fapu {
    /// Eye separation: distance between the pupils, 3.5.x − 3.6.x.
    pub es0: f32,
    /// Iris diameter: distance between the eyelids, 3.1.y − 3.3.y.
    pub irisd0: f32,
    /// Eye–nose separation: 3.5.y − 9.15.y.
    pub ens0: f32,
    /// Mouth–nose separation: 9.15.y − 2.2.y.
    pub mns0: f32,
    /// Mouth width: 8.3.x − 8.4.x.
    pub mw0: f32,
}

/// Feature points that [`Fapu::from_feature_points`] needed and did not find.
#[derive(Clone, PartialEq, Eq, Debug, thiserror::Error)]
#[error("cannot compute {}: feature point{} {} not defined", .units.join(", "), if .missing.len() == 1 { "" } else { "s" }, .missing.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "))]
pub struct MissingFeaturePoints {
    /// The FAPU that could not be computed, e.g. `["MNS0", "MW0"]`.
    pub units: Vec<&'static str>,
    /// The points that were missing.
    pub missing: Vec<FeaturePointId>,
}

impl Fapu {
    /// The size of one unit: the FAPU distance divided by 1024, or 1e-5 rad for AU.
    pub fn unit(&self, unit: FapUnit) -> f32 {
        match unit {
            FapUnit::Es => self.es0 / 1024.0,
            FapUnit::Irisd => self.irisd0 / 1024.0,
            FapUnit::Ens => self.ens0 / 1024.0,
            FapUnit::Mns => self.mns0 / 1024.0,
            FapUnit::Mw => self.mw0 / 1024.0,
            FapUnit::Au => ANGLE_UNIT,
        }
    }

    /// The FAPU of a face, from the rest positions of its feature points, by the definitions of
    /// ISO/IEC 14496-2 ([`FapuEstimate::from_feature_points`]).
    pub fn from_feature_points(
        position: impl Fn(FeaturePointId) -> Option<[f32; 3]>,
    ) -> Result<Fapu, MissingFeaturePoints> {
        FapuEstimate::from_feature_points(position).complete()
    }

    /// The five distances with their names, in the order ES0, IRISD0, ENS0, MNS0, MW0.
    pub fn named(&self) -> [(&'static str, f32); 5] {
        [
            ("ES0", self.es0),
            ("IRISD0", self.irisd0),
            ("ENS0", self.ens0),
            ("MNS0", self.mns0),
            ("MW0", self.mw0),
        ]
    }
}

/// The FAPU as far as a face's feature points go: each distance whose points are placed (an
/// editor shows these while the points are being placed).
#[derive(Clone, PartialEq, Debug, Default)]
pub struct FapuEstimate {
    /// ES0, when both pupils are placed.
    pub es0: Option<f32>,
    /// IRISD0, when an eye's upper and lower lids are placed.
    pub irisd0: Option<f32>,
    /// ENS0, when a pupil and 9.15 are placed.
    pub ens0: Option<f32>,
    /// MNS0, when 9.15 and 2.2 are placed.
    pub mns0: Option<f32>,
    /// MW0, when both mouth corners are placed.
    pub mw0: Option<f32>,
    missing: Vec<FeaturePointId>,
}

impl FapuEstimate {
    /// The distances by the definitions of ISO/IEC 14496-2 from the rest positions of the
    /// feature points. Where the standard allows either eye (IRISD0) or names one pupil for a
    /// height (ENS0), the mean of the eyes that are defined is used.
    pub fn from_feature_points(
        position: impl Fn(FeaturePointId) -> Option<[f32; 3]>,
    ) -> FapuEstimate {
        let mut missing = Vec::new();
        let mut get = |name: &str| {
            let id: FeaturePointId = name
                .parse()
                .expect("the FAPU definitions name valid points");
            let found = position(id);
            if found.is_none() && !missing.contains(&id) {
                missing.push(id);
            }
            found
        };
        let mean = |values: &[Option<f32>]| {
            let known: Vec<f32> = values.iter().flatten().copied().collect();
            (!known.is_empty()).then(|| known.iter().sum::<f32>() / known.len() as f32)
        };

        let (l_top, l_bottom, r_top, r_bottom) = (get("3.1"), get("3.3"), get("3.2"), get("3.4"));
        let irisd0 = mean(&[
            l_top.zip(l_bottom).map(|(t, b)| t[1] - b[1]),
            r_top.zip(r_bottom).map(|(t, b)| t[1] - b[1]),
        ]);
        let (l_pupil, r_pupil) = (get("3.5"), get("3.6"));
        let es0 = l_pupil.zip(r_pupil).map(|(l, r)| l[0] - r[0]);
        let nose = get("9.15");
        let pupil_height = mean(&[l_pupil.map(|p| p[1]), r_pupil.map(|p| p[1])]);
        let ens0 = pupil_height.zip(nose).map(|(eye, nose)| eye - nose[1]);
        let mns0 = nose.zip(get("2.2")).map(|(nose, lip)| nose[1] - lip[1]);
        let mw0 = get("8.3").zip(get("8.4")).map(|(l, r)| l[0] - r[0]);
        FapuEstimate {
            es0,
            irisd0,
            ens0,
            mns0,
            mw0,
            missing,
        }
    }

    /// The five distances with their names, in the order ES0, IRISD0, ENS0, MNS0, MW0.
    pub fn named(&self) -> [(&'static str, Option<f32>); 5] {
        [
            ("ES0", self.es0),
            ("IRISD0", self.irisd0),
            ("ENS0", self.ens0),
            ("MNS0", self.mns0),
            ("MW0", self.mw0),
        ]
    }

    /// All five distances, or which could not be computed and the points they need.
    pub fn complete(&self) -> Result<Fapu, MissingFeaturePoints> {
        match (self.es0, self.irisd0, self.ens0, self.mns0, self.mw0) {
            (Some(es0), Some(irisd0), Some(ens0), Some(mns0), Some(mw0)) => Ok(Fapu {
                es0,
                irisd0,
                ens0,
                mns0,
                mw0,
            }),
            _ => Err(self.missing()),
        }
    }

    /// The distances that could not be computed and the points behind them.
    pub(crate) fn missing(&self) -> MissingFeaturePoints {
        let units: Vec<&'static str> = self
            .named()
            .iter()
            .filter(|(_, value)| value.is_none())
            .map(|(name, _)| *name)
            .collect();
        // Only the points behind the units that failed are worth naming.
        let missing = self
            .missing
            .iter()
            .copied()
            .filter(|id| needed_by(&units, *id))
            .collect();
        MissingFeaturePoints { units, missing }
    }

    /// The computed distances, the others taken from `typed`.
    pub fn or(&self, typed: Fapu) -> Fapu {
        Fapu {
            es0: self.es0.unwrap_or(typed.es0),
            irisd0: self.irisd0.unwrap_or(typed.irisd0),
            ens0: self.ens0.unwrap_or(typed.ens0),
            mns0: self.mns0.unwrap_or(typed.mns0),
            mw0: self.mw0.unwrap_or(typed.mw0),
        }
    }
}

fn needed_by(units: &[&str], id: FeaturePointId) -> bool {
    let name = id.to_string();
    units.iter().any(|unit| {
        let points: &[&str] = match *unit {
            "ES0" => &["3.5", "3.6"],
            "IRISD0" => &["3.1", "3.3", "3.2", "3.4"],
            "ENS0" => &["3.5", "3.6", "9.15"],
            "MNS0" => &["9.15", "2.2"],
            _ => &["8.3", "8.4"],
        };
        points.contains(&name.as_str())
    })
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;

    fn points(list: &[(&str, [f32; 3])]) -> HashMap<FeaturePointId, [f32; 3]> {
        list.iter().map(|(n, p)| (n.parse().unwrap(), *p)).collect()
    }

    #[test]
    fn computes_the_standard_definitions() {
        let face = points(&[
            ("3.1", [30.0, 36.0, 30.0]),
            ("3.3", [30.0, 20.0, 30.0]),
            ("3.2", [-30.0, 36.0, 30.0]),
            ("3.4", [-30.0, 20.0, 30.0]),
            ("3.5", [34.5, 28.0, 28.0]),
            ("3.6", [-34.5, 28.0, 28.0]),
            ("9.15", [0.0, -23.0, 40.0]),
            ("2.2", [0.0, -53.0, 35.0]),
            ("8.3", [25.0, -55.0, 30.0]),
            ("8.4", [-25.0, -55.0, 30.0]),
        ]);
        let fapu = Fapu::from_feature_points(|id| face.get(&id).copied()).unwrap();
        assert_eq!(
            fapu,
            Fapu {
                es0: 69.0,
                irisd0: 16.0,
                ens0: 51.0,
                mns0: 30.0,
                mw0: 50.0
            }
        );
        assert!((fapu.unit(FapUnit::Mns) - 30.0 / 1024.0).abs() < 1e-9);
        assert_eq!(fapu.unit(FapUnit::Au), 1e-5);
    }

    #[test]
    fn one_eye_is_enough_for_the_iris_diameter() {
        let face = points(&[
            ("3.1", [30.0, 36.0, 30.0]),
            ("3.3", [30.0, 20.0, 30.0]),
            ("3.5", [34.5, 28.0, 28.0]),
            ("3.6", [-34.5, 28.0, 28.0]),
            ("9.15", [0.0, -23.0, 40.0]),
            ("2.2", [0.0, -53.0, 35.0]),
            ("8.3", [25.0, -55.0, 30.0]),
            ("8.4", [-25.0, -55.0, 30.0]),
        ]);
        let fapu = Fapu::from_feature_points(|id| face.get(&id).copied()).unwrap();
        assert_eq!(fapu.irisd0, 16.0);
    }

    #[test]
    fn names_the_missing_points() {
        let face = points(&[("3.5", [34.5, 28.0, 28.0]), ("3.6", [-34.5, 28.0, 28.0])]);
        let err = Fapu::from_feature_points(|id| face.get(&id).copied()).unwrap_err();
        assert_eq!(err.units, ["IRISD0", "ENS0", "MNS0", "MW0"]);
        assert_eq!(
            err.to_string(),
            "cannot compute IRISD0, ENS0, MNS0, MW0: feature points 3.1, 3.3, 3.2, 3.4, 9.15, \
             2.2, 8.3, 8.4 not defined"
        );
    }
}
