"""Graded tests of exercise 06 (jerk-limited motion). Expected values come from Ruckig, not scara.trajectory."""

import numpy as np

from scara.grading import assert_close, points

REVOLUTE = (2.0, 5.0, 50.0)  # course limits of phi0..phi4: v_max [rad/s], a_max [rad/s²], j_max [rad/s³]
STROKE = (0.5, 2.0, 20.0)  # course limits of h3: [m/s], [m/s²], [m/s³]
DURATION_HINT = (
    "(each jerk ramp lasts t_j = a_max/j_max; v_max is reached after t_j + t_a + t_j; the cruise covers the rest)"
)


def _ruckig(distance, v_max, a_max, j_max):
    """Return (phase durations (7,), jerks (7,), ruckig.Trajectory) of Ruckig's minimum-time move."""
    import ruckig

    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [float(distance)]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v_max], [a_max], [j_max]
    traj = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1).calculate(inp, traj)
    assert result == ruckig.Result.Working, f"Ruckig failed on the reference case: {result}"
    profile = traj.profiles[0][0]
    return np.array(profile.t), np.array(profile.j), traj


def _long_moves(rng, n):
    """Moves in the case 'both limits reached' for the course limits of both joint kinds."""
    for k in range(n):
        v, a, j = REVOLUTE if k % 2 == 0 else STROKE
        d_min = v * (v / a + a / j)  # shortest move that still cruises at v_max
        yield rng.choice([-1.0, 1.0]) * d_min * rng.uniform(1.05, 6.0), v, a, j


@points(1)
def test_phase_durations_course_example(exercise):
    ex = exercise("ex06_motion")
    expected, _, _ = _ruckig(3.0, *REVOLUTE)
    got = np.asarray(ex.phase_durations(3.0, *REVOLUTE), dtype=float)
    assert_close(got, expected, 1e-9, "phase durations of a 3 rad move with the course limits", "s", DURATION_HINT)


@points(2)
def test_phase_durations_match_ruckig(exercise):
    ex = exercise("ex06_motion")
    rng = np.random.default_rng(6)
    for d, v, a, j in _long_moves(rng, 12):
        expected, _, _ = _ruckig(abs(d), v, a, j)
        got = np.asarray(ex.phase_durations(abs(d), v, a, j), dtype=float)
        ctx = f"for distance={abs(d):.4f}, v_max={v}, a_max={a}, j_max={j} {DURATION_HINT}"
        assert_close(got, expected, 1e-9, "phase durations", "s", ctx)
        assert_close(got.sum(), expected.sum(), 1e-9, "total duration", "s", ctx)


@points(1)
def test_phase_durations_negative_distance(exercise):
    ex = exercise("ex06_motion")
    expected, _, _ = _ruckig(-1.7, *STROKE)
    got = np.asarray(ex.phase_durations(-1.7, *STROKE), dtype=float)
    assert_close(got, expected, 1e-9, "phase durations of a move of -1.7 m", "s", "(durations are never negative)")


def _profiles_of_every_case():
    """Ruckig profiles (durations, jerks, trajectory) covering the four cases and both signs."""
    cases = [(3.0, *REVOLUTE), (0.5, *REVOLUTE), (0.05, *REVOLUTE), (-1.0, 0.2, 5.0, 50.0), (-0.3, *STROKE)]
    return [(_ruckig(*c), c) for c in cases]


@points(1)
def test_sample_profile_start_and_end(exercise):
    ex = exercise("ex06_motion")
    for (durations, jerks, _traj), case in _profiles_of_every_case():
        T = float(np.sum(durations))
        s, v, a = (np.asarray(x, dtype=float) for x in ex.sample_profile(durations, jerks, np.array([0.0, T])))
        ctx = f"for the move {case[0]} with limits {case[1:]}"
        assert_close(s, [0.0, case[0]], 1e-9, "position at the start and at the end", "", ctx)
        assert_close(v, [0.0, 0.0], 1e-9, "velocity at the start and at the end", "/s", ctx)
        assert_close(a, [0.0, 0.0], 1e-9, "acceleration at the start and at the end", "/s²", ctx)


@points(2)
def test_sample_profile_matches_ruckig(exercise):
    ex = exercise("ex06_motion")
    for (durations, jerks, traj), case in _profiles_of_every_case():
        t = np.linspace(0.0, traj.duration, 201)
        s, v, a = (np.asarray(x, dtype=float) for x in ex.sample_profile(durations, jerks, t))
        ref = np.array([traj.at_time(x) for x in t])[:, :, 0]
        ctx = f"for the move {case[0]} with limits {case[1:]} (integrate s, v, a exactly inside each phase)"
        assert_close(s, ref[:, 0], 1e-9, "position", "", ctx)
        assert_close(v, ref[:, 1], 1e-9, "velocity", "/s", ctx)
        assert_close(a, ref[:, 2], 1e-8, "acceleration", "/s²", ctx)


@points(1)
def test_sample_profile_before_and_after(exercise):
    ex = exercise("ex06_motion")
    (durations, jerks, traj), case = _profiles_of_every_case()[0]
    t = np.array([-1.0, -1e-3, traj.duration + 1e-3, traj.duration + 5.0])
    s, v, a = (np.asarray(x, dtype=float) for x in ex.sample_profile(durations, jerks, t))
    ctx = "(before t = 0 at rest at 0; after the end at rest at the goal)"
    assert_close(s, [0.0, 0.0, case[0], case[0]], 1e-9, "position outside the move", "", ctx)
    assert_close(v, np.zeros(4), 1e-12, "velocity outside the move", "/s", ctx)
    assert_close(a, np.zeros(4), 1e-12, "acceleration outside the move", "/s²", ctx)
