"""Every claim's conditions pinned: quantity, comparison, threshold and the kind of basis.

The generic tests (``tests/falsifier_checks.py``) prove each condition can fail on its own
at the threshold declared; this table proves the declared threshold is the one reviewed.
Loosening a threshold, turning a comparison round, dropping a condition or relabelling a
basis fails here, so such a change is made in this table too, where review sees it. The
numbers are the documents' and the physical tolerances stated beside each declaration
(their sources are the declarations' ``Basis`` texts), not outputs of a run.
"""

import pytest

from diagrams import experiments
from diagrams.claims import declared

PINNED = {
    'wu_lin.ex1.drrac_one_touch': [
        ('σ_min touches (drrac)', '==', 1.0, 'document'),
        ('largest position error over the final second', '<', 1.0, 'physical'),
    ],
    'wu_lin.ex1.darac_several_touches': [
        ('σ_min touches (darac)', '>=', 2.0, 'document'),
        ('σ_min touches (drrac)', '==', 1.0, 'document'),
    ],
    'wu_lin.ex1.free_wrist_keeps_moving': [
        ('mean ‖q̇‖ over the last 0.5 s, wrist free', '>', 0.01, 'physical'),
        ('mean ‖q̇‖ over the last 0.5 s, wrist held', '<', 0.001, 'physical'),
    ],
    'wu_lin.ex2.drrac_stops_at_boundary': [
        ('largest distance to the nearest boundary point over the final second', '<', 2.0, 'physical'),
        ('mean ‖q̇‖ over the last 0.5 s', '<', 0.001, 'physical'),
    ],
    'wu_lin.ex2.darac_fluctuates': [
        ('residual speed DARAC / DRRAC', '>', 10.0, 'physical'),
    ],
    'wu_lin.ex3.wrist_counter_rotation': [
        ('|mean (q̇4 − q̇6)/2| over the last second, DARAC / DRRAC', '>', 10.0, 'physical'),
    ],
    'singularity_robust.puma.through_wrist.pseudoinverse_exact_away': [
        ('max ‖J q̇ − ẋ‖ / max ‖ẋ‖ of the pseudoinverse, |q5| ≥ 10°', '<', 1e-09, 'noise'),
    ],
    'singularity_robust.puma.through_wrist.damped_rates_bounded': [
        ('peak joint speed, pseudoinverse / fastest damped inverse', '>=', 10.0, 'physical'),
    ],
    'singularity_robust.puma.through_wrist.damped_accuracy': [
        ('largest position error of the damped inverses', '<', 10.0, 'physical'),
        ('largest final position error of the damped inverses', '<', 0.1, 'physical'),
    ],
    'singularity_robust.puma.through_wrist.modified_removes_jump': [
        ('largest jump between samples, pseudoinverse / modified', '>=', 10.0, 'physical'),
        ('largest jump between samples / peak joint speed, modified pseudoinverse', '<', 0.1, 'physical'),
    ],
    'singularity_robust.puma.near_wrist.dls_trades_accuracy': [
        ('peak joint speed, pseudoinverse / DLS', '>=', 2.0, 'physical'),
        ('largest position error, DLS / pseudoinverse', '>=', 10.0, 'physical'),
    ],
    'singularity_robust.puma.outside_workspace.dls_bounded': [
        ('peak joint speed, pseudoinverse / DLS', '>=', 10.0, 'physical'),
        ('peak joint speed, DLS', '<', 10000.0, 'physical'),
    ],
    'singularity_robust.ur5.through_wrist.pseudoinverse_exact_away': [
        ('max ‖J q̇ − ẋ‖ / max ‖ẋ‖ of the pseudoinverse, |q5| ≥ 10°', '<', 1e-09, 'noise'),
    ],
    'singularity_robust.ur5.through_wrist.damped_rates_bounded': [
        ('peak joint speed, pseudoinverse / fastest damped inverse', '>=', 10.0, 'physical'),
    ],
    'singularity_robust.ur5.through_wrist.damped_accuracy': [
        ('largest position error of the damped inverses', '<', 10.0, 'physical'),
        ('largest final position error of the damped inverses', '<', 0.1, 'physical'),
    ],
    'singularity_robust.ur5.through_wrist.modified_removes_jump': [
        ('largest jump between samples, pseudoinverse / modified', '>=', 10.0, 'physical'),
        ('largest jump between samples / peak joint speed, modified pseudoinverse', '<', 0.1, 'physical'),
    ],
    'singularity_robust.ur5.near_wrist.dls_trades_accuracy': [
        ('peak joint speed, pseudoinverse / DLS', '>=', 2.0, 'physical'),
        ('largest position error, DLS / pseudoinverse', '>=', 10.0, 'physical'),
    ],
    'singularity_robust.ur5.outside_workspace.dls_bounded': [
        ('peak joint speed, pseudoinverse / DLS', '>=', 10.0, 'physical'),
        ('peak joint speed, DLS', '<', 10000.0, 'physical'),
    ],
    'sciavicco87.run1.collides_and_passes_limit': [
        ('closest approach of link 4 to c (free)', '<', 6.0, 'physical'),
        ('largest q3 − (−80°) (free)', '>', 0.0, 'document'),
    ],
    'sciavicco87.run2.distance_tends_to_threshold': [
        ('closest approach of link 4 to c (obs)', '<', 30.0, 'document'),
        ('closest approach of link 4 to c (obs)', '>', 6.0, 'physical'),
        ('|final distance − d_o| (obs)', '<', 1.0, 'physical'),
        ('largest q3 − (−80°) (obs)', '>', 0.0, 'document'),
    ],
    'sciavicco87.run3.joint_braked_at_threshold': [
        ('largest q3 − (−80°) (lim)', '<', 0.0, 'document'),
        ('|final q3 − (−82°)| (lim)', '<', 0.1, 'physical'),
        ('max tracking error, lim / unconstrained', '<', 10.0, 'document'),
    ],
    'sciavicco87.run4.constraints_met': [
        ('largest q3 − (−80°) (both)', '<', 0.0, 'document'),
        ('closest approach of link 4 to c (both)', '>', 6.0, 'physical'),
        ('|final distance − d_o| (both)', '<', 1.0, 'physical'),
    ],
    'sciavicco87.run4.release_follows_obstacle': [
        ('joint-limit release − obstacle activation (both)', '>', 0.0, 'document'),
        ('q3 inside its threshold after the release (both)', '>', 0.1, 'physical'),
        ('q3 inside its threshold after the release (lim)', '<', 0.1, 'physical'),
    ],
    'sciavicco87.tracking.steady_state_zero': [
        ('tracking error 2 s after the line ends (obs)', '<', 0.12, 'document'),
        ('tracking error 2 s after the line ends (both)', '<', 0.12, 'document'),
    ],
    'sciavicco87.tracking.maintained_under_constraints': [
        ('max tracking error, obs / unconstrained', '<', 10.0, 'document'),
        ('max tracking error, both / unconstrained', '<', 10.0, 'document'),
    ],
    'sciavicco87.law10.obstacle_held': [
        ('d_o − closest approach (l10)', '<', 1.0, 'physical'),
        ('max tracking error (l10)', '<', 0.12, 'document'),
    ],
    'sciavicco87.law10.both_held': [
        ('|max q3 − (−82°)| (b10)', '<', 0.1, 'physical'),
        ('d_o − closest approach (b10)', '<', 1.0, 'physical'),
    ],
    'sciavicco87.xarm7.sphere_avoided': [
        ('signed distance forearm–sphere (free)', '<', 0.0, 'physical'),
        ('threshold − closest approach (kept)', '<', 1.0, 'physical'),
        ('max tracking error (kept)', '<', 0.1, 'physical'),
    ],
    'sciavicco87.sampling.chattering_is_alpha_T': [
        ('obstacle-constraint switches per sample from its activation (T0p25_aT1)', '>=', 0.5, 'physical'),
        ('obstacle-constraint switches per sample from its activation (T0p5_aT1)', '>=', 0.5, 'physical'),
        ('obstacle-constraint switches per sample from its activation (T1)', '>=', 0.5, 'physical'),
        ('obstacle-constraint switches per sample from its activation (T2_aT1)', '>=', 0.5, 'physical'),
        ('obstacle-constraint flag changes (T0p25_a1000)', '<=', 2.0, 'document'),
        ('obstacle-constraint flag changes (T0p5_a1000)', '<=', 2.0, 'document'),
    ],
    'sciavicco87.sampling.release_margin_keeps_switching': [
        ('obstacle-constraint switches per sample from its activation (rm)', '>=', 0.5, 'physical'),
        ("step gain at the obstacle constraint's activation (rm)", '>', 2.0, 'physical'),
        ('closest approach of link 4 to c (rm)', '>', 6.0, 'physical'),
    ],
    'trussarm.square.fine_cuts_error': [
        ('max error coarse / fine', '>=', 6.5, 'document'),
        ('max error with fine positioning', '<=', 0.2, 'document'),
        ('largest actuator extension, fine', '<=', 76.2, 'physical'),
        ('largest actuator extension, coarse', '<=', 76.2, 'physical'),
    ],
    'trussarm.circle.fine_cuts_error': [
        ('max error coarse / fine', '>=', 6.5, 'document'),
        ('max error with fine positioning', '<=', 0.2, 'document'),
        ('largest actuator extension, fine', '<=', 76.2, 'physical'),
        ('largest actuator extension, coarse', '<=', 76.2, 'physical'),
    ],
    'trussarm.velocity.error_falls_with_nt': [
        ('(error n_t=20 / n_t=50) / (50/20)', '>=', 0.8, 'physical'),
        ('(error n_t=50 / n_t=100) / (100/50)', '>=', 0.8, 'physical'),
        ('(error n_t=100 / n_t=150) / (150/100)', '>=', 0.8, 'physical'),
        ('(error n_t=150 / n_t=200) / (200/150)', '>=', 0.8, 'physical'),
        ('(error n_t=200 / n_t=1000) / (1000/200)', '>=', 0.8, 'physical'),
    ],
    'trussarm.performance.stack_heights': [
        ('|stack home − thesis 1.9345 m|', '<=', 2.0, 'physical'),
        ('|stack +6 cm − thesis 1.675 m|', '<=', 2.0, 'physical'),
        ('|stack −6 cm − thesis 2.109 m|', '<=', 2.0, 'physical'),
    ],
    'trussarm.performance.reach_hierarchy': [
        ('(hierarchy − controllable fraction) / its standard error', '>', 2.0, 'noise'),
    ],
    'trussarm.performance.exact_model_reaches_the_rest': [
        ('(accurate − approximate-model hierarchy fraction) / its standard error', '>', 2.0,
         'noise'),
        ('(accurate-model hierarchy − controllable fraction) / its standard error', '>', 2.0,
         'noise'),
    ],
    'trussarm.performance.posture_2_most_dexterous': [
        ('η of posture 2 / largest of postures 1, 3, 4', '>=', 1.0, 'document'),
        ('σ_min of posture 2 / largest of postures 1, 3, 4', '>=', 1.0, 'document'),
        ('condition number of posture 2 / smallest of postures 1, 3, 4', '<=', 1.0, 'document'),
        ('joint-range availability of posture 2 / smallest of postures 1, 3, 4', '<=', 1.0,
         'document'),
    ],
    'trussarm.performance.broyden_optimum': [
        ('goals Broyden failed', '==', 0.0, 'physical'),
        ('goals SLSQP failed', '==', 0.0, 'physical'),
        ('largest cost difference Broyden − SLSQP', '<', 1e-06, 'noise'),
    ],
    'trussarm.performance.tip_speed': [
        ('tip speed along x / thesis 20 cm/s', '>=', 0.5, 'physical'),
        ('tip speed along x / thesis 20 cm/s', '<=', 2.0, 'physical'),
        ('tip speed along z / thesis 5 cm/s', '>=', 0.5, 'physical'),
        ('tip speed along z / thesis 5 cm/s', '<=', 2.0, 'physical'),
        ('(x / z tip speed) / thesis 20/5', '>=', 0.5, 'document'),
    ],
    'tosunoglu.three_link.plain.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.three_link.integral.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.three_link.integral_same_gains.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.three_link.hand.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.three_link.refresh6.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.t3_776.50hz.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.t3_776.200hz.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.t3_776.5hz.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.t3_776.delay.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.t3_776.initial_error.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.t3_776.implementation_delay.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.three_link.pi.adaptation_helps': [
        ('total rms tracking error √Σ rms_j², fixed model / adaptive', '>=', 1.25, 'choice'),
    ],
    'tosunoglu.three_link.integral_removes_offset': [
        ('largest steady-state error without integral feedback', '>', 0.1, 'physical'),
        ('steady-state error without / with integral feedback', '>=', 10.0, 'physical'),
    ],
    'tosunoglu.three_link.integral_removes_offset_no_adaptation': [
        ('largest steady-state error without integral feedback', '>', 0.1, 'physical'),
        ('steady-state error without / with integral feedback', '>=', 10.0, 'physical'),
    ],
    'tosunoglu.t3_776.50hz.steady_state_error_vanishes': [
        ('largest steady-state error (mean |e| over the last 0.5 s)', '<', 0.01, 'physical'),
    ],
    'tosunoglu.t3_776.200hz.steady_state_error_vanishes': [
        ('largest steady-state error (mean |e| over the last 0.5 s)', '<', 0.01, 'physical'),
    ],
    'tosunoglu.t3_776.5hz.steady_state_error_vanishes': [
        ('largest steady-state error (mean |e| over the last 0.5 s)', '<', 0.01, 'physical'),
    ],
    'tosunoglu.t3_776.delay.steady_state_error_vanishes': [
        ('largest steady-state error (mean |e| over the last 0.5 s)', '<', 0.01, 'physical'),
    ],
    'tosunoglu.t3_776.initial_error.steady_state_error_vanishes': [
        ('largest steady-state error (mean |e| over the last 0.5 s)', '<', 0.01, 'physical'),
    ],
    'tosunoglu.t3_776.implementation_delay.steady_state_error_vanishes': [
        ('largest steady-state error (mean |e| over the last 0.5 s)', '<', 0.01, 'physical'),
    ],
    'tosunoglu.t3_776.refresh_50hz_vs_200hz': [
        ("peak overshoot of the reference robot's motion, 50 Hz / 200 Hz", '>', 1.1, 'choice'),
    ],
    'tosunoglu.t3_776.refresh_5hz_vs_200hz': [
        ("peak overshoot of the reference robot's motion, 5 Hz / 200 Hz", '>', 1.1, 'choice'),
    ],
    'tosunoglu.three_link.lyapunov_decreases_outside_region': [
        ('share of the samples outside the bound region', '>=', 0.1, 'choice'),
        ('share of those on which V does not decrease', '<=', 0.010000000000000009, 'document'),
        ('median |V̇ numerical − (−eᵀQe + 2vᵀz′)| / |−eᵀQe + 2vᵀz′|', '<', 0.001, 'noise'),
    ],
}


CLAIMS = {c.key: c for c in declared(experiments.families())}


def test_the_pinned_table_and_the_declarations_name_the_same_claims():
    assert sorted(PINNED) == sorted(CLAIMS)


@pytest.mark.parametrize("key", sorted(PINNED))
def test_each_condition_is_as_reviewed(key):
    declared_conditions = [(c.quantity.name, c.op, float(c.threshold), c.basis.kind)
                           for c in CLAIMS[key].conditions]
    assert declared_conditions == PINNED[key]
