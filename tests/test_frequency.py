"""Savaresi's frequency-domain gains: for a linear car they are the moduli of its transfer
functions (python-control), and the nonlinear MR car's are reported per controller."""

import numpy as np
import pytest

from semiactive import InputError, LinearDamper, QuarterCar
from semiactive.controllers import make_controller
from semiactive.frequency import frequency_response


def test_linear_car_gains_are_its_transfer_functions():
    import control

    car, c = QuarterCar(), 1500.0
    f = np.array([0.7, 1.2, 3.0, 8.0, 11.0, 20.0])
    fr = frequency_response(make_controller("passive"), f, damper=LinearDamper(c))
    M, C, K, H, L = car.matrices()
    Minv = np.linalg.inv(M)
    Ct = C + c * (H @ H.T)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ Ct]])
    B = np.vstack([np.zeros((2, 1)), -Minv @ L])
    out = np.vstack([A[3], car.k1 / car.weight * np.array([1.0, 0, 0, 0])])
    D = np.vstack([B[3], [[-car.k1 / car.weight]]])
    sys_ = control.ss(A, B, out, D)
    resp = sys_(2j * np.pi * f)  # (outputs, inputs, freqs)
    np.testing.assert_allclose(fr.acc, np.abs(resp[0, 0]), rtol=1e-2)
    np.testing.assert_allclose(fr.tyre, np.abs(resp[1, 0]), rtol=1e-2)


def test_bad_frequencies():
    with pytest.raises(InputError, match="positive numbers"):
        frequency_response(make_controller("passive"), [1.0, -2.0])
