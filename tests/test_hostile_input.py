"""Hostile input (issue 20, section 4): typed errors that name the bad value and the way out."""

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.exceptions import (
    LeadJointTypeError,
    LimitsTypeError,
    ModelTypeError,
    RunFileError,
    SingularityTypeError,
    StateError,
    TaskTypeError,
    type_error_of,
)


@pytest.fixture(scope="module")
def lamina():
    return srp.paper_example()


def test_a_robot_name_for_the_robot_says_how_to_make_one(lamina):
    with pytest.raises(ModelTypeError, match=r"Robot.from_example\('sixr'\) or .*from_urdf") as e:
        srp.Tracker("sixr", lamina.task)
    assert e.value.value == "sixr" and "sixr" in e.value.choices


@pytest.mark.parametrize(
    "setting, error",
    [
        ({"switch_ratio": "x"}, LeadJointTypeError),
        ({"kp": "250"}, TaskTypeError),
        ({"start_tolerance": "1e-3"}, TaskTypeError),
        ({"singular_tolerance": "x"}, SingularityTypeError),
        ({"max_joint_rate": None}, LimitsTypeError),
        ({"period": "0.01"}, LimitsTypeError),
    ],
)
def test_tracker_numbers_that_are_not_numbers_name_the_parameter(lamina, setting, error):
    (name, value), = setting.items()
    with pytest.raises(error, match=rf"^{name} must be a .*number.*, got {value!r}$"):
        lamina.tracker(**setting)


@pytest.mark.parametrize("name, value", [("rate", "90"), ("tolerance", "x"), ("duration", "1"),
                                         ("noise", "x")])  # fmt: skip
def test_simulate_numbers_that_are_not_numbers_name_the_parameter(lamina, name, value):
    with pytest.raises(TaskTypeError, match=rf"^{name} must be a .*number, got {value!r}$"):
        srp.simulate(lamina.tracker(), lamina.q0, **{name: value})


def test_switch_ratio_inf_never_switches_and_one_is_refused(lamina):
    assert lamina.tracker(switch_ratio=np.inf).selector.switch_ratio == np.inf
    with pytest.raises(srp.LeadJointError, match="switch_ratio must be a number > 1, got 1"):
        lamina.tracker(switch_ratio=1)


def test_every_domain_error_used_for_settings_has_a_type_twin():
    for error in (srp.TaskError, srp.LimitsError, srp.SingularityError, srp.LeadJointError,
                  srp.StateError, srp.ModelError, srp.RunFileError):  # fmt: skip
        twin = type_error_of(error)
        assert issubclass(twin, error) and issubclass(twin, TypeError), error


@pytest.mark.parametrize("value", [True, [1.0, True], np.bool_(True), "1", None])
def test_a_bool_or_a_string_is_not_a_limit(value):
    with pytest.raises(LimitsTypeError, match="velocity limit must be real numbers"):
        srp.Limits(velocity=value)
    assert srp.Limits(velocity=[1.0, 2]).velocity.tolist() == [1.0, 2.0]


def test_integrate_names_the_expected_size():
    robot = srp.Robot.from_example("ur5")
    with pytest.raises(StateError, match=r"v must have shape \(6,\), got \(5,\)"):
        robot.integrate(np.zeros(6), np.zeros(5))
    with pytest.raises(StateError, match=r"q must have shape \(6,\), got \(7,\)"):
        robot.integrate(np.zeros(7), np.zeros(6))
    assert np.allclose(robot.integrate([0.0] * 6, [0.1] * 6), 0.1)  # lists are converted


@pytest.fixture(scope="module")
def run_arrays(lamina, tmp_path_factory):
    path = srp.simulate(lamina.tracker(), lamina.q0, rate=30).save(
        tmp_path_factory.mktemp("run") / "run.npz"
    )
    with np.load(path) as archive:
        return {k: archive[k] for k in archive.files}


def test_run_file_with_a_meta_nested_too_deeply(run_arrays, tmp_path):
    path = tmp_path / "deep.npz"
    np.savez_compressed(path, **dict(run_arrays, meta=np.array("[" * 10000)))
    with pytest.raises(RunFileError, match="its meta nests too deeply"):
        srp.Run.load(path)


def test_run_file_with_an_unknown_field_names_it_and_the_known_ones(run_arrays, tmp_path):
    path = tmp_path / "extra.npz"
    np.savez_compressed(path, **run_arrays, colour=np.zeros(2))
    with pytest.raises(RunFileError, match="has unknown fields 'colour'") as e:
        srp.Run.load(path)
    assert e.value.value == ["colour"] and "q" in e.value.choices and "meta" in e.value.choices
    np.savez_compressed(path, **run_arrays)
    assert srp.Run.load(path).joint_names  # the same arrays without it load
