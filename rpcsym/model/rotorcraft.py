"""The air-resonance vehicle: matrices of a generated model (chosen by name), state space in seconds."""
from __future__ import annotations

import math
from functools import cached_property
from types import ModuleType
from typing import Mapping

import numpy as np

from rpcsym.core.statespace import first_order
from rpcsym.parameters.registry import SPEC_BY_NAME, unknown_name_error
from rpcsym.parameters.values import Params, bo105
from rpcsym.model.catalog import as_model_name, derivatives_module, evaluate, model_module, resolve_model

__all__ = ["Rotorcraft", "STATES", "INPUTS", "generated_module"]

#: Degrees of freedom of the built-in models, in the order of the rows and columns of M, C, K (a model's own
#: coordinates: :attr:`Rotorcraft.states`).
STATES: tuple[str, ...] = ("beta_1c", "beta_1s", "zeta_1c", "zeta_1s", "alpha_x", "alpha_y")
#: Inputs, in the order of the columns of B.
INPUTS: tuple[str, ...] = ("theta_1c", "theta_1s")
MATRIX_NAMES: tuple[str, ...] = ("M", "C", "K", "B", "D")


def generated_module(model: str | bool) -> ModuleType:
    """The generated module of one model (by name, see :mod:`rpcsym.model.catalog`; a bool is the older
    ``residualize`` switch)."""
    return model_module(as_model_name(model))


def check_blade_geometry(params: Params) -> None:
    """Consistency of the uniform-blade mass model with the lag hinge (see ``docs/model.md``).

    The blade mass is uniform from r0 to R with ``m_b (R^2 + R r0 + r0^2)/3 = I_beta``; r0 must be real,
    non-negative within 1 % of R, and inboard of the lag hinge.

    Raises
    ------
    ValueError
        Naming the parameters and the allowed range.
    """
    m, R, inertia = params["blade_mass"], params["radius"], params["blade_flap_inertia"]
    disc = 12 * inertia / m - 3 * R**2
    lo, hi = 0.99 * m * R**2 / 3, m * R**2
    if disc < 0 or not (lo <= inertia < hi):
        raise ValueError(f"blade_flap_inertia {inertia:g} kg m^2 is inconsistent with blade_mass {m:g} kg and "
                         f"radius {R:g} m: allowed [{lo:.4g}, {hi:.4g}) (uniform blade from r0 to R)")
    r0 = (-R + math.sqrt(disc)) / 2
    lag_hinge = params["lag_hinge_offset"]
    if r0 >= lag_hinge * R:
        raise ValueError(f"lag_hinge_offset {lag_hinge:g} must exceed the blade root "
                         f"r0/R = {r0 / R:.4g} implied by blade_mass and blade_flap_inertia")


class Rotorcraft:
    """The linear air-resonance model of a helicopter in hover, one generated model chosen by name.

    ``M q'' + C q' + K q = B u`` with derivatives with respect to the azimuth ``psi = Omega t``, the
    coordinates ``q`` of the model (:attr:`states`; the built-in models: ``[beta_1c, beta_1s, zeta_1c,
    zeta_1s, alpha_x, alpha_y]`` in rad), ``u = [theta_1c, theta_1s]`` (rad) and the lateral seat
    acceleration ``y = R Omega^2 D q''`` (m/s^2). Rows are non-dimensionalised by ``I_beta Omega^2`` (see
    ``docs/model.md``).

    Parameters
    ----------
    params : Params, optional
        Parameter set; default the nominal BO105 (:func:`rpcsym.bo105`).
    model : str, optional
        A generated model (``rpcsym models``); default ``"residualized"`` (statically residualized blade
        pitch, Table 3 model); ``"rigid"``: rigid control chain (Table 2 model).
    residualize : bool, optional
        The older switch: ``False`` means ``model="rigid"``, ``True`` ``model="residualized"``.

    Attributes
    ----------
    model : str
        The model's name.
    states, cyclic : tuple of str
        Its coordinates (row order) and those that enter only through their rates.
    parameters : tuple of str
        The parameters its matrices take (:meth:`Params.vector` order).

    Raises
    ------
    ValueError
        Unknown model (the valid ones listed, the closest suggested), ``residualize`` contradicting
        ``model``, or an inconsistent blade geometry.
    """

    def __init__(self, params: Params | None = None, model: str | None = None, residualize: bool | None = None):
        if params is None:
            params = bo105()
        if not isinstance(params, Params):
            raise TypeError(f"params must be rpcsym.Params, not {type(params).__name__}")
        if isinstance(model, bool):  # Rotorcraft(p, True): the older positional residualize
            model, residualize = None, model
        self.model = resolve_model(model, residualize)
        check_blade_geometry(params)
        self.params = params
        self._module = module = model_module(self.model)
        self.states: tuple[str, ...] = tuple(module.STATES)
        self.parameters: tuple[str, ...] = tuple(module.PARAMETERS)
        self.cyclic: tuple[str, ...] = tuple(getattr(module, "CYCLIC", ("alpha_x", "alpha_y")))
        self.inputs: tuple[str, ...] = tuple(getattr(module, "INPUTS", INPUTS))
        self._vector = params.vector(self.parameters)
        # the compiled kernel where it runs: every matrix and every derivative in one call (catalog.evaluate)
        (M, C, K, B, D), self._derivatives = evaluate(self.model, self._vector)
        self.M, self.C, self.K, self.B, self.D = M, C, K, B, D

    @property
    def residualize(self) -> bool:
        """``True`` unless the model is ``rigid`` (the older switch; prefer :attr:`model`)."""
        return self.model != "rigid"

    def __reduce__(self):
        return (Rotorcraft, (self.params, self.model))

    def __repr__(self) -> str:
        return f"Rotorcraft({self.model}, omega={self.params.omega:g} rad/s)"

    def replace(self, **changes: float) -> "Rotorcraft":
        """A new vehicle with some parameters changed (same model)."""
        return Rotorcraft(self.params.replace(**changes), self.model)

    @cached_property
    def _all_derivatives(self):
        if self._derivatives is not None:
            return self._derivatives
        return derivatives_module(self.model).derivatives(self._vector)

    def derivatives(self, name: str) -> Mapping[str, np.ndarray]:
        """Partial derivatives of the non-dimensional matrices with respect to one parameter.

        Parameters
        ----------
        name : str
            A parameter name. Parameters that the model's matrices do not take (loop gearings,
            ``ct_sigma`` held fixed, a parameter of another model, ...) give zero matrices.

        Returns
        -------
        dict
            Keys ``M, C, K, B, D``; each entry is d(matrix)/d(parameter), per unit of the parameter.
        """
        if name not in SPEC_BY_NAME:
            raise unknown_name_error(name)
        mats = (self.M, self.C, self.K, self.B, self.D)
        if name not in self.parameters:
            return {k: np.zeros_like(m) for k, m in zip(MATRIX_NAMES, mats)}
        i = self.parameters.index(name)
        return {k: d[i] for k, d in zip(MATRIX_NAMES, self._all_derivatives)}

    def parameter_derivatives(self) -> Mapping[str, np.ndarray]:
        """Partial derivatives of the non-dimensional matrices with respect to every parameter of the model.

        Returns
        -------
        dict
            Keys ``M, C, K, B, D``; axis 0 runs over :attr:`parameters` (shapes ``(P, n, n)``, ``(P, n, 2)``,
            ``(P, 1, n)``), per unit of each parameter. Read-only views shared with :meth:`derivatives`.
        """
        return dict(zip(MATRIX_NAMES, self._all_derivatives))

    def state_space(self):
        """First-order form in seconds.

        State ``x = [q, dq/dt]`` (rad, rad/s; order of :attr:`states`), inputs ``[theta_1c, theta_1s]`` in
        rad, output the lateral seat acceleration in m/s^2 (positive to the right).

        Returns
        -------
        A, B, C, D : ndarray
            Shapes (2n, 2n), (2n, 2), (1, 2n), (1, 2) with n = ``len(self.states)`` (12 states for the
            built-in 6-DOF models).
        """
        # y = R Omega^2 D q'' = R D d2q/dt2 (rpcsym.core.statespace)
        return first_order(self.M, self.C, self.K, self.B, self.D, self.params.omega, self.params.radius)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states of :meth:`state_space`: the coordinates (rad), then their rates ``<q>_dot`` (rad/s)."""
        from rpcsym.model.interop import rate_names

        return rate_names(self.states)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs of :meth:`state_space` (rad)."""
        return tuple(self.inputs)

    #: Name of the output of :meth:`state_space`: the lateral seat acceleration (m/s^2).
    OUTPUT_NAME = "a_Y_seat"

    def to_control(self):
        """The vehicle as a python-control ``StateSpace`` (seconds; needs ``pip install 'rpcsym[interop]'``).

        States :attr:`state_names`, inputs ``theta_1c, theta_1s`` (rad), output ``a_Y_seat`` (m/s^2); the
        matrices of :meth:`state_space`.

        Examples
        --------
        >>> import rpcsym
        >>> sys = rpcsym.Rotorcraft().to_control()  # doctest: +SKIP
        >>> sys.input_labels, sys.output_labels  # doctest: +SKIP
        (['theta_1c', 'theta_1s'], ['a_Y_seat'])
        """
        from rpcsym.model.interop import control_state_space

        return control_state_space(self.state_space(), self.state_names, self.input_names, (self.OUTPUT_NAME,),
                                   name="rotorcraft")

    def to_scipy(self):
        """The vehicle as a ``scipy.signal.StateSpace`` (the matrices of :meth:`state_space`; states in the order
        of :attr:`state_names`, inputs ``theta_1c, theta_1s``, output ``a_Y_seat``)."""
        from rpcsym.model.interop import scipy_state_space

        return scipy_state_space(self.state_space())

    def modes(self, **kwargs):
        """Every eigenvalue with frequency, damping, eigenvector and a physical name.

        See :func:`rpcsym.model.modes.compute_modes` for the keywords and the naming rule.
        """
        from rpcsym.model.modes import compute_modes

        return compute_modes(self, **kwargs)

    def eigenvalues(self) -> np.ndarray:
        """All 2n eigenvalues in rad/s (unsorted); see :meth:`modes` for named modes."""
        A = self.state_space()[0]
        return np.linalg.eigvals(A)
