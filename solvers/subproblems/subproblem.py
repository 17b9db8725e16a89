"""The base of the planner's convex subproblems: one skeleton, two forms of one problem.

A subproblem is built once per problem shape and re-solved with new data. It holds the
problem twice over: a *direct* program (prebuilt sparse matrices handed to Clarabel or
OSQP, updated in place) and a *cvxpy form* (the same problem over named ``cp.Parameter``s,
DPP). The options pick one; it is built in the constructor, the other only on demand
(``program`` / ``cvxpy_form``), so the solver comparison can run either.

``solve(...)`` is the same everywhere: the subclass's ``validate`` checks the inputs and
returns them as a small frozen dataclass (``SubproblemError`` on bad data), then
``solve_direct`` or ``solve_cvxpy`` runs. Every result keeps that dataclass as ``data``, so
a failed solve can be re-run and examined: ``inspect(result.data)`` is the cvxpy problem
with its Parameters assigned, ready for ``problem.solve(solver=..., verbose=True)``.

A subclass gives only what differs::

    conic: ClassVar[bool]             # SOCP (direct = Clarabel) or QP (direct = OSQP/Clarabel)
    validate(*args) -> DataT          # checked inputs
    build_direct() -> ProgramT        # the direct program and its block ids (a dataclass)
    solve_direct(data) -> ResultT
    formulate() -> FormT              # the cvxpy form (a dataclass of named Parameters)
    assign(form, data) -> cp.Problem  # Parameters from data; returns the problem to solve
    solve_cvxpy(data) -> ResultT
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

from solvers.programs.status import SolverOptions

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp

DataT = TypeVar("DataT")
ResultT = TypeVar("ResultT")
ProgramT = TypeVar("ProgramT")
FormT = TypeVar("FormT")


class Subproblem(ABC, Generic[DataT, ResultT, ProgramT, FormT]):
    """A convex subproblem with a direct program and a cvxpy form; see the module notes.

    Type parameters: DataT (validated inputs), ResultT (what ``solve`` returns), ProgramT
    (the direct program), FormT (the cvxpy form).
    """

    conic: ClassVar[bool]

    def __init__(self, options: SolverOptions) -> None:
        self.options = options
        self._program: ProgramT | None = None
        self._form: FormT | None = None
        self.prepare()

    @property
    def direct(self) -> bool:
        """Whether the options select the direct program (else the cvxpy form)."""
        return self.options.direct if self.conic else self.options.direct_qp

    def prepare(self) -> None:
        """Build the form the options select (the constructor's last step)."""
        if self.direct:
            self._program = self.build_direct()
        else:
            self._form = self.formulate()

    @property
    def program(self) -> ProgramT:
        """The direct program, built on first use when the options did not select it."""
        if self._program is None:
            self._program = self.build_direct()
        return self._program

    @property
    def cvxpy_form(self) -> FormT:
        """The cvxpy form, built on first use when the options did not select it."""
        if self._form is None:
            self._form = self.formulate()
        return self._form

    def solve(self, *args: Any, **kwargs: Any) -> ResultT:
        """Validate the inputs (the subclass's ``validate`` signature), solve by the path
        the options select, return the result (which keeps the validated data)."""
        data = self.validate(*args, **kwargs)
        if self.direct:
            return self.solve_direct(data)
        return self.solve_cvxpy(data)

    def inspect(self, data: DataT) -> cp.Problem:
        """The cvxpy problem with its Parameters assigned from ``data`` (e.g. a failed
        result's ``data``), to re-run verbosely or with another solver."""
        return self.assign(self.cvxpy_form, data)

    # --- what a subproblem gives --------------------------------------------------------
    @abstractmethod
    def validate(self, *args: Any, **kwargs: Any) -> DataT:
        """The checked inputs; ``SubproblemError`` for bad data."""

    @abstractmethod
    def build_direct(self) -> ProgramT:
        """The direct program, its constant blocks written."""

    @abstractmethod
    def solve_direct(self, data: DataT) -> ResultT:
        """Write ``data`` into the direct program, solve, unpack."""

    @abstractmethod
    def formulate(self) -> FormT:
        """The cvxpy form over Parameters (DPP)."""

    @abstractmethod
    def assign(self, form: FormT, data: DataT) -> cp.Problem:
        """Assign ``form``'s Parameters from ``data``; the problem to solve."""

    @abstractmethod
    def solve_cvxpy(self, data: DataT) -> ResultT:
        """Assign, solve through cvxpy, unpack."""
