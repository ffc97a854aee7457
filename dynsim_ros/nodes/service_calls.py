"""
Service calls that survive a lost reply.

A ROS service is two topics, and Fast DDS discovers their two directions
separately: a client may see the server ready (its request reaches the
server) while the server has not yet matched the client's reply reader.
The server waits 100 ms for that match and otherwise drops the reply, so on
a loaded machine the first call after start-up can stay unanswered for
ever.  :func:`call` sends an idempotent request again until it is answered.
"""

import time

#: Wall seconds after which a request still without an answer is sent again.
RESEND_PERIOD = 2.0


def call(send, advance, timeout, what, resend=RESEND_PERIOD):
    """
    Send a request and wait for its answer, sending it again while none comes.

    Only for requests that may be repeated (pause, resume, reset, a
    parameter set to the same value): the server may handle one more than
    once.

    Parameters
    ----------
    send : callable
        ``send()`` sends the request and returns its future.
    advance : callable
        ``advance(seconds)`` lets callbacks run for up to ``seconds``: spins
        an executor, or sleeps while another thread spins.
    timeout : float
        Wall seconds to wait in all.
    what : str
        Names the call in the error.
    resend : float, optional
        Wall seconds between sends (default :data:`RESEND_PERIOD`).

    Returns
    -------
    object
        The answer (the first future that completed).

    Raises
    ------
    TimeoutError
        ``no answer from <what> within <timeout> s``.

    """
    deadline = time.monotonic() + timeout
    futures = []
    while True:
        futures.append(send())
        resend_at = min(deadline, time.monotonic() + resend)
        while True:
            done = next((f for f in futures if f.done()), None)
            if done is not None:
                for future in futures:
                    if future is not done:
                        future.cancel()
                return done.result()
            if time.monotonic() >= resend_at:
                break
            advance(0.005)
        if time.monotonic() >= deadline:
            raise TimeoutError(f'no answer from {what} within {timeout:g} s')
