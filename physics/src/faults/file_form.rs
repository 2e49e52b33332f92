//! The scenario-file form of a fault profile: one flat table whose `profile` key says which of
//! the other keys apply; turned into a [`FaultProfile`] and validated while parsing.

use super::{FaultKind, FaultProfile, FaultProfileError, FaultShape};
use serde::{Deserialize, Serialize};

/// The `profile` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum ProfileName {
    Step,
    Ramp,
    Drift,
    StuckAt,
    Intermittent,
}

impl ProfileName {
    /// The name as written in a file.
    fn as_str(self) -> &'static str {
        match self {
            ProfileName::Step => "step",
            ProfileName::Ramp => "ramp",
            ProfileName::Drift => "drift",
            ProfileName::StuckAt => "stuck-at",
            ProfileName::Intermittent => "intermittent",
        }
    }
}

/// A fault profile as written in a file (keys documented on [`FaultProfile`]).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FaultProfileFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    kind: Option<FaultKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    amplitude: Option<f64>,
    onset_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    profile: Option<ProfileName>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ramp_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rate_per_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    period_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    duty: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pattern_seed: Option<u64>,
}

impl TryFrom<FaultProfileFile> for FaultProfile {
    type Error = FaultProfileError;

    fn try_from(f: FaultProfileFile) -> Result<Self, Self::Error> {
        // Without `profile`, the keys are the old step-or-ramp form.
        let name = f.profile.unwrap_or(match f.ramp_s {
            Some(r) if r != 0.0 => ProfileName::Ramp,
            _ => ProfileName::Step,
        });
        let allowed: &[&str] = match name {
            ProfileName::Step if f.profile.is_none() => &["kind", "amplitude", "ramp_s"],
            ProfileName::Step => &["kind", "amplitude"],
            ProfileName::Ramp => &["kind", "amplitude", "ramp_s"],
            ProfileName::Drift => &["kind", "amplitude", "rate_per_s"],
            ProfileName::StuckAt => &[],
            ProfileName::Intermittent => &["kind", "amplitude", "period_s", "duty", "pattern_seed"],
        };
        let given = [
            ("kind", f.kind.is_some()),
            ("amplitude", f.amplitude.is_some()),
            ("ramp_s", f.ramp_s.is_some()),
            ("rate_per_s", f.rate_per_s.is_some()),
            ("period_s", f.period_s.is_some()),
            ("duty", f.duty.is_some()),
            ("pattern_seed", f.pattern_seed.is_some()),
        ];
        if let Some((key, _)) = given.iter().find(|(k, g)| *g && !allowed.contains(k)) {
            return Err(FaultProfileError::KeyNotApplicable {
                profile: name.as_str(),
                key,
            });
        }
        let need = |key: &'static str, v: Option<f64>| {
            v.ok_or(FaultProfileError::MissingKey {
                profile: name.as_str(),
                key,
            })
        };
        let kind = || {
            f.kind.ok_or(FaultProfileError::MissingKey {
                profile: name.as_str(),
                key: "kind",
            })
        };
        let shape = match name {
            ProfileName::Step => FaultShape::Step {
                kind: kind()?,
                amplitude: need("amplitude", f.amplitude)?,
            },
            ProfileName::Ramp => FaultShape::Ramp {
                kind: kind()?,
                amplitude: need("amplitude", f.amplitude)?,
                ramp_s: need("ramp_s", f.ramp_s)?,
            },
            ProfileName::Drift => FaultShape::Drift {
                kind: kind()?,
                rate_per_s: need("rate_per_s", f.rate_per_s)?,
                cap: f.amplitude,
            },
            ProfileName::StuckAt => FaultShape::StuckAt,
            ProfileName::Intermittent => FaultShape::Intermittent {
                kind: kind()?,
                amplitude: need("amplitude", f.amplitude)?,
                period_s: need("period_s", f.period_s)?,
                duty: need("duty", f.duty)?,
                pattern_seed: f.pattern_seed.unwrap_or_default(),
            },
        };
        let p = FaultProfile {
            onset_s: f.onset_s,
            shape,
        };
        p.validate()?;
        Ok(p)
    }
}

impl From<FaultProfile> for FaultProfileFile {
    fn from(p: FaultProfile) -> Self {
        let mut f = FaultProfileFile {
            kind: p.kind(),
            amplitude: None,
            onset_s: p.onset_s,
            profile: None,
            ramp_s: None,
            rate_per_s: None,
            period_s: None,
            duty: None,
            pattern_seed: None,
        };
        f.profile = Some(match p.shape {
            FaultShape::Step { amplitude, .. } => {
                f.amplitude = Some(amplitude);
                ProfileName::Step
            }
            FaultShape::Ramp {
                amplitude, ramp_s, ..
            } => {
                (f.amplitude, f.ramp_s) = (Some(amplitude), Some(ramp_s));
                ProfileName::Ramp
            }
            FaultShape::Drift {
                rate_per_s, cap, ..
            } => {
                (f.amplitude, f.rate_per_s) = (cap, Some(rate_per_s));
                ProfileName::Drift
            }
            FaultShape::StuckAt => ProfileName::StuckAt,
            FaultShape::Intermittent {
                amplitude,
                period_s,
                duty,
                pattern_seed,
                ..
            } => {
                f.amplitude = Some(amplitude);
                (f.period_s, f.duty) = (Some(period_s), Some(duty));
                f.pattern_seed = Some(pattern_seed);
                ProfileName::Intermittent
            }
        });
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(table: &str) -> Result<FaultProfile, String> {
        #[derive(Deserialize)]
        struct One {
            fault: FaultProfile,
        }
        toml::from_str::<One>(&format!("fault = {table}"))
            .map(|o| o.fault)
            .map_err(|e| e.message().to_string())
    }

    #[test]
    fn the_old_form_is_a_step_or_a_ramp() {
        let step = parse(r#"{ kind = "additive", amplitude = 0.08, onset_s = 250 }"#);
        let step0 = parse(r#"{ kind = "additive", amplitude = 0.08, onset_s = 250, ramp_s = 0 }"#);
        let ramp =
            parse(r#"{ kind = "multiplicative", amplitude = -0.2, onset_s = 10, ramp_s = 5.0 }"#);
        let expected_step = FaultProfile::step_or_ramp(FaultKind::Additive, 0.08, 250.0, 0.0);
        assert_eq!(step, Ok(expected_step));
        assert_eq!(step0, Ok(expected_step));
        assert_eq!(
            ramp,
            Ok(FaultProfile {
                onset_s: 10.0,
                shape: FaultShape::Ramp {
                    kind: FaultKind::Multiplicative,
                    amplitude: -0.2,
                    ramp_s: 5.0
                }
            })
        );
    }

    #[test]
    fn every_profile_round_trips_through_toml_and_json() {
        let tables = [
            r#"{ kind = "additive", amplitude = 0.08, onset_s = 250, profile = "step" }"#,
            r#"{ kind = "additive", amplitude = 0.08, onset_s = 250, profile = "ramp", ramp_s = 3 }"#,
            r#"{ kind = "additive", onset_s = 250, profile = "drift", rate_per_s = 1e-4 }"#,
            r#"{ kind = "additive", amplitude = 0.08, onset_s = 250, profile = "drift", rate_per_s = 1e-4 }"#,
            r#"{ onset_s = 250, profile = "stuck-at" }"#,
            r#"{ kind = "multiplicative", amplitude = -0.3, onset_s = 5, profile = "intermittent", period_s = 20, duty = 0.25, pattern_seed = 9 }"#,
        ];
        #[derive(Serialize, Deserialize)]
        struct One {
            fault: FaultProfile,
        }
        for t in tables {
            let p = parse(t).unwrap_or_else(|e| panic!("{t}: {e}"));
            let toml_text = toml::to_string(&One { fault: p }).expect("serialises");
            let back: One = toml::from_str(&toml_text).expect("parses back");
            assert_eq!(back.fault, p, "{toml_text}");
            let json = serde_json::to_string(&p).expect("serialises");
            let back: FaultProfile = serde_json::from_str(&json).expect("parses back");
            assert_eq!(back, p, "{json}");
            assert!(json.contains("\"profile\""), "{json}");
        }
        // An intermittent fault without a pattern seed uses seed 0.
        let p = parse(
            r#"{ kind = "additive", amplitude = 1, onset_s = 0, profile = "intermittent", period_s = 1, duty = 0.5 }"#,
        );
        assert!(matches!(
            p,
            Ok(FaultProfile {
                shape: FaultShape::Intermittent {
                    pattern_seed: 0,
                    ..
                },
                ..
            })
        ));
    }

    #[test]
    fn keys_a_profile_does_not_use_are_rejected() {
        for (table, profile, key) in [
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, profile = "step", ramp_s = 0 }"#,
                "step",
                "ramp_s",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, rate_per_s = 1 }"#,
                "step",
                "rate_per_s",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, ramp_s = 2, duty = 0.5 }"#,
                "ramp",
                "duty",
            ),
            (
                r#"{ kind = "additive", onset_s = 0, profile = "drift", rate_per_s = 1, ramp_s = 2 }"#,
                "drift",
                "ramp_s",
            ),
            (
                r#"{ kind = "additive", onset_s = 0, profile = "stuck-at" }"#,
                "stuck-at",
                "kind",
            ),
            (
                r#"{ amplitude = 1, onset_s = 0, profile = "stuck-at" }"#,
                "stuck-at",
                "amplitude",
            ),
        ] {
            let expected = FaultProfileError::KeyNotApplicable { profile, key }.to_string();
            assert_eq!(parse(table), Err(expected), "{table}");
        }
    }

    #[test]
    fn missing_and_unknown_keys_are_rejected() {
        for (table, profile, key) in [
            (r#"{ amplitude = 1, onset_s = 0 }"#, "step", "kind"),
            (
                r#"{ kind = "additive", onset_s = 0, ramp_s = 3 }"#,
                "ramp",
                "amplitude",
            ),
            (
                r#"{ kind = "additive", onset_s = 0, profile = "ramp", amplitude = 1 }"#,
                "ramp",
                "ramp_s",
            ),
            (
                r#"{ kind = "additive", onset_s = 0, profile = "drift" }"#,
                "drift",
                "rate_per_s",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, profile = "intermittent", period_s = 1 }"#,
                "intermittent",
                "duty",
            ),
        ] {
            let expected = FaultProfileError::MissingKey { profile, key }.to_string();
            assert_eq!(parse(table), Err(expected), "{table}");
        }
        for table in [
            r#"{ kind = "additive", amplitude = 1, onset_s = 0, cap = 2 }"#,
            r#"{ kind = "additive", amplitude = 1, onset_s = 0, profile = "sticky" }"#,
            r#"{ kind = "additive", amplitude = 1 }"#,
        ] {
            assert!(parse(table).is_err(), "{table}");
        }
    }

    #[test]
    fn values_are_validated_while_parsing() {
        for (table, name) in [
            (
                r#"{ kind = "additive", amplitude = nan, onset_s = 0 }"#,
                "amplitude",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = inf }"#,
                "onset_s",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, ramp_s = -5 }"#,
                "ramp_s",
            ),
            (
                r#"{ kind = "multiplicative", amplitude = -1.2, onset_s = 0 }"#,
                "amplitude",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, profile = "intermittent", period_s = 1, duty = 0 }"#,
                "duty",
            ),
            (
                r#"{ kind = "additive", amplitude = 1, onset_s = 0, profile = "intermittent", period_s = -1, duty = 1 }"#,
                "period_s",
            ),
        ] {
            let e = parse(table).expect_err(table);
            assert!(
                e.starts_with(&format!("parameter {name} = ")),
                "{table}: {e}"
            );
        }
    }

    /// The way a scenario adds its `target`: flattened beside the profile's keys.
    #[test]
    fn a_profile_flattens_into_a_table_with_a_target() {
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Section {
            target: String,
            #[serde(flatten)]
            profile: FaultProfile,
        }
        let s: Section = toml::from_str(
            r#"target = "x2"
kind = "additive"
amplitude = 0.08
onset_s = 250
profile = "drift"
rate_per_s = 1e-4"#,
        )
        .expect("parses");
        assert_eq!(s.target, "x2");
        assert_eq!(
            s.profile.shape,
            FaultShape::Drift {
                kind: FaultKind::Additive,
                rate_per_s: 1e-4,
                cap: Some(0.08)
            }
        );
        let unknown = toml::from_str::<Section>(
            r#"target = "x2"
onset_s = 250
profile = "stuck-at"
typo = 1"#,
        );
        assert!(unknown.is_err_and(|e| e.message().contains("typo")));
        let bad = toml::from_str::<Section>(
            r#"target = "x2"
onset_s = 250
profile = "stuck-at"
amplitude = 1"#,
        );
        assert!(bad.is_err_and(|e| e.message().contains("does not apply")));
    }
}
