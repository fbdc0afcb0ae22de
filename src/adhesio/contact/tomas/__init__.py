"""The contact model of Tomas (2007): one module per degree of freedom (normal, adhesion,
tangential, rolling, twisting), the reversal memory they share (masing), the closed-form Masing
branches (branches), the history row (history), the parameter vector (params), the 6-DOF kernel
(kernels), the single-contact lab (lab) and the tables of ``adhesio limits`` (limits)."""
