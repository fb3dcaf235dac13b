//! Settings by name, as JSON objects, split by owner as the core splits them: a rig's
//! (`RigSettings`: every character of the rig shares them), a state's (`StepSettings`: each
//! character's own), or both in one object as Python's keywords take them (what the deprecated
//! `posefield_solver_new` and `posefield_batch_new` read).

use posefield_core::settings::Settings;
use posefield_core::solver::{Method, RigSettings, SolverSettings, StepSettings};
use serde_json::{Map, Value};

use crate::status::{Failure, Outcome};

/// Settings by name, as the caller gave them.
pub(crate) type Given = Map<String, Value>;

/// `text` as a JSON object of setting names to values (null: none given).
pub(crate) fn json_object(text: Option<&str>) -> Outcome<Given> {
    let Some(text) = text else {
        return Ok(Given::new());
    };
    match serde_json::from_str::<Value>(text) {
        Ok(Value::Object(map)) => Ok(map),
        _ => Err(Failure::invalid(format!(
            "settings_json must be a JSON object of setting names to values, like \
             {{\"max_iterations\": 20, \"full_body\": true}}; got {text:?}"
        ))),
    }
}

/// A rig's settings: `given` merged into the defaults; a setting each character has of its own
/// is refused, naming it and listing the rig's.
pub(crate) fn of_rig(given: &Given) -> Outcome<RigSettings> {
    let goes = " (give it to posefield_states_new or posefield_states_set_settings)";
    Ok(RigSettings::merged_refusing_own(given, goes)?)
}

/// A character's own settings on a rig made with `rig`: `given` merged into the defaults (a
/// rig's setting there is the core's "cannot change per character"), then `method` when given.
pub(crate) fn of_state(
    rig: &RigSettings,
    method: Option<&str>,
    given: &Given,
) -> Outcome<StepSettings> {
    let mut settings = StepSettings::default().merged_for(rig, given)?;
    if let Some(method) = method {
        settings.method = Method::parse(method)?;
    }
    Ok(settings)
}

/// Every setting from one object, as Python's keywords give them, then `method` when given.
pub(crate) fn of_both(method: Option<&str>, given: &Given) -> Outcome<SolverSettings> {
    let mut settings = SolverSettings::merged(given)?;
    if let Some(method) = method {
        settings.step.method = Method::parse(method)?;
    }
    Ok(settings)
}

/// Settings as a JSON object of every setting by name.
pub(crate) fn to_json(settings: &impl Settings) -> Outcome<String> {
    serde_json::to_string(settings).map_err(|e| Failure::invalid(format!("settings: {e}")))
}
