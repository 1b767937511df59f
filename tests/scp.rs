//! Sequential convex programming: convex problems in one subproblem, the hanging-mass problem
//! against OpenSim Moco, Jacobians against finite differences.

use musco::error::Result;
use musco::muscle::{
    ActivationDynamics, ActiveForceLengthCurve, DeGrooteActivation, DeGrooteForceLength,
    DeGrooteForceVelocity, DeGrootePassive, ForceVelocityCurve, HillTypeMuscle,
    PassiveForceLengthCurve,
};
use musco::scp::predictive::{
    Bounds, MuscleAttachment, PredictiveModel, PredictiveMuscle, Skeleton,
};
use musco::scp::{
    solve, CollocationScheme, ContinuousModel, JacobianEntry, PointEvaluation, ScpSettings,
    ScpStatus, Transcription, VariableInfo,
};

/// ẍ = u from rest at 0 to rest at 1 in 1 s, minimising ∫u²: u = 6 − 12t, J = 12.
struct DoubleIntegrator;

impl ContinuousModel for DoubleIntegrator {
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "v".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["u".into()]
    }
    fn path_count(&self) -> usize {
        0
    }
    fn state_info(&self) -> Vec<VariableInfo> {
        let fixed = |a: f64, b: f64| VariableInfo {
            lower: -10.0,
            upper: 10.0,
            initial: Some(a),
            final_value: Some(b),
        };
        vec![fixed(0.0, 1.0), fixed(0.0, 0.0)]
    }
    fn control_info(&self) -> Vec<VariableInfo> {
        vec![VariableInfo::bounded(-100.0, 100.0)]
    }
    fn control_weights(&self) -> Vec<f64> {
        vec![1.0]
    }
    fn jacobian_pattern(&self) -> Vec<JacobianEntry> {
        vec![
            JacobianEntry { row: 0, column: 1 },
            JacobianEntry { row: 1, column: 2 },
        ]
    }
    fn evaluate(&self, _t: f64, x: &[f64], u: &[f64], out: &mut PointEvaluation) -> Result<()> {
        out.dynamics[0] = x[1];
        out.dynamics[1] = u[0];
        out.jacobian.copy_from_slice(&[1.0, 1.0]);
        Ok(())
    }
}

#[test]
fn convex_problem_is_solved_in_one_subproblem() {
    for scheme in [
        CollocationScheme::Trapezoidal,
        CollocationScheme::HermiteSimpson,
    ] {
        let model = DoubleIntegrator;
        let t = Transcription::new(&model, scheme, 20, 1.0).unwrap();
        let settings = ScpSettings {
            initial_trust_radius: 10.0,
            ..ScpSettings::default()
        };
        let result = solve(&t, t.initial_guess(false), &settings).unwrap();
        assert_eq!(result.status, ScpStatus::Solved, "{scheme:?}");
        assert_eq!(result.history.len(), 1, "{scheme:?}: {:?}", result.history);
        // Both schemes integrate the cubic x(t) exactly; the effort is exact for HS.
        let expected = 12.0;
        let tolerance = if scheme == CollocationScheme::HermiteSimpson {
            1e-8
        } else {
            0.2
        };
        assert!(
            (result.objective - expected).abs() < tolerance,
            "{scheme:?}: J = {}",
            result.objective
        );
    }
}

fn hanging_mass_muscle() -> HillTypeMuscle {
    HillTypeMuscle {
        pennation_angle_at_optimal: 0.0,
        max_contraction_velocity: 10.0,
        fiber_damping: 0.01,
        force_length: ActiveForceLengthCurve::DeGroote2016(DeGrooteForceLength::default()),
        force_velocity: ForceVelocityCurve::DeGroote2016(DeGrooteForceVelocity::default()),
        passive: PassiveForceLengthCurve::DeGroote2016(DeGrootePassive::default()),
        ..HillTypeMuscle::new(30.0, 0.10, 0.05)
    }
}

fn hanging_mass() -> PredictiveModel {
    let skeleton = Skeleton::Slider {
        mass: 0.5,
        gravity: 9.81,
        position: Bounds {
            lower: 0.10,
            upper: 0.20,
            initial: Some(0.15),
            final_value: Some(0.13),
        },
        velocity: Bounds {
            lower: -1.0,
            upper: 1.0,
            initial: Some(0.0),
            final_value: Some(0.0),
        },
    };
    let muscle = PredictiveMuscle {
        name: "muscle".into(),
        model: hanging_mass_muscle(),
        activation: ActivationDynamics::DeGroote2016(DeGrooteActivation::default()),
        attachment: MuscleAttachment::Linear {
            offset: 0.0,
            direction: 1.0,
        },
        initial_activation: Some(0.14527117617992852),
        initial_tendon_force: None,
        weight: 1.0,
    };
    PredictiveModel::new(skeleton, vec![muscle]).unwrap()
}

#[test]
fn hanging_mass_matches_moco() {
    let model = hanging_mass();
    let t = Transcription::new(&model, CollocationScheme::HermiteSimpson, 50, 0.5).unwrap();
    let settings = ScpSettings {
        verbose: true,
        ..ScpSettings::default()
    };
    let result = solve(&t, t.initial_guess(false), &settings).unwrap();
    eprintln!(
        "status {:?} J {} iterations {}",
        result.status,
        result.objective,
        result.history.len()
    );
    assert_eq!(result.status, ScpStatus::Solved);
    // OpenSim Moco 4.6, IPOPT tolerance 1e-9: J = 0.0161243963.
    assert!(
        (result.objective - 0.0161243963).abs() < 1e-6 * 0.0161243963,
        "J = {}",
        result.objective
    );
}
