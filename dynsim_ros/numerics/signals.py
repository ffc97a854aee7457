"""
Input signals from a one-line SPEC, shared by ``simulate`` and controllers.

``const:V``, ``step:V0,V1,T_STEP`` (V0 before T_STEP, V1 from it on),
``ramp:V0,SLOPE`` and ``sine:OFFSET,AMPLITUDE,FREQ_HZ``; time in seconds.

Frame times ``t0 + n h`` carry rounding errors (``11 * 0.03`` is
``0.32999999999999996``), so a time within ``STEP_RTOL`` of ``T_STEP``
(relative) counts as ``T_STEP`` itself.  :meth:`Signal.before` gives the
value just before a time (the left limit): an integrator stage at the end of
a frame takes it, so a step on the frame grid starts with the frame that
begins at ``T_STEP``, not inside the frame that ends there.
"""

import math

#: Relative tolerance within which a time counts as the step time.
STEP_RTOL = 1e-12

_ARITY = {'const': 1, 'step': 3, 'ramp': 2, 'sine': 3}
FORMS = 'const:V, step:V0,V1,T_STEP, ramp:V0,SLOPE or sine:OFFSET,AMPLITUDE,FREQ_HZ'


class Signal:
    """
    A scalar signal of time parsed from a SPEC.

    Parameters
    ----------
    spec : str
        The SPEC text.

    Raises
    ------
    ValueError
        When the SPEC is malformed; the message shows the accepted forms.

    """

    def __init__(self, spec):
        self.spec = spec
        kind, _, args = str(spec).partition(':')
        kind = kind.strip()
        try:
            values = [float(a) for a in args.split(',')] if args.strip() else []
        except ValueError:
            values = None
        if (kind not in _ARITY or values is None or len(values) != _ARITY[kind]
                or not all(math.isfinite(v) for v in values)):
            raise ValueError(f"signal '{spec}' is not valid; use {FORMS} (finite numbers)")
        self.kind = kind
        self.values = tuple(values)
        self._tolerance = STEP_RTOL * abs(values[2]) if kind == 'step' else 0.0

    def __call__(self, t):
        """Return the signal's value at time ``t`` [s]."""
        v = self.values
        if self.kind == 'const':
            return v[0]
        if self.kind == 'step':
            return v[1] if t >= v[2] - self._tolerance else v[0]
        if self.kind == 'ramp':
            return v[0] + v[1] * t
        return v[0] + v[1] * math.sin(2.0 * math.pi * v[2] * t)

    def before(self, t):
        """Return the value just before time ``t`` [s]; differs from ``self(t)`` at a step only."""
        if self.kind == 'step':
            v = self.values
            return v[1] if t > v[2] + self._tolerance else v[0]
        return self(t)
