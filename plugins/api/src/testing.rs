//! Checks for a plugin's own tests.

use std::fmt::Debug;

use serde::de::DeserializeOwned;

use crate::deformer::{PluginInfo, parse_params};

/// Checks that the defaults a plugin lists in [`PluginInfo::params`] are what its params type
/// gives by `Default`: every listed default parses as that field (an unknown name or a value
/// of the wrong type fails) and together they equal `P::default()`. The message says which.
///
/// ```
/// # use serde::Deserialize;
/// # use xface_plugin_api::{PluginInfo, testing::check_param_defaults};
/// #[derive(Deserialize, Debug, PartialEq)]
/// #[serde(deny_unknown_fields, default)]
/// struct Params { sigma: f32 }
/// impl Default for Params { fn default() -> Self { Params { sigma: 0.4 } } }
///
/// let info = PluginInfo::new("gaussian", "1.0.0", "a bell").param("sigma", "0.4", "width");
/// assert_eq!(check_param_defaults::<Params>(&info), Ok(()));
/// let wrong = PluginInfo::new("gaussian", "1.0.0", "a bell").param("sigma", "0.5", "width");
/// assert!(check_param_defaults::<Params>(&wrong).is_err());
/// ```
pub fn check_param_defaults<P>(info: &PluginInfo) -> Result<(), String>
where
    P: DeserializeOwned + Default + PartialEq + Debug,
{
    // Each default is RON text already; the struct around them is the only text added.
    let fields: Vec<String> = info
        .params
        .iter()
        .map(|p| [p.name.as_str(), p.default.as_str()].join(": "))
        .collect();
    let text = ["(", &fields.join(", "), ")"].concat();
    let parsed: P = parse_params(Some(&text)).map_err(|e| {
        format!(
            "{}: the listed defaults {text} do not parse: {e}",
            info.name
        )
    })?;
    let default = P::default();
    if parsed == default {
        Ok(())
    } else {
        Err(format!(
            "{}: the listed defaults {text} give {parsed:?}, but Default gives {default:?}",
            info.name
        ))
    }
}
