"""``nodes.service_calls.call``: a repeatable request is sent again until it is answered."""

from concurrent.futures import Future
import time

from dynsim_ros.nodes.service_calls import call
import pytest


class Server:
    """A server that loses the replies to the first ``lost`` requests."""

    def __init__(self, lost):
        self.lost = lost
        self.futures = []

    def send(self):
        future = Future()
        self.futures.append(future)
        if len(self.futures) > self.lost:
            future.set_result(f'answer {len(self.futures)}')
        return future


def test_answered_at_once_is_sent_once():
    server = Server(lost=0)
    assert call(server.send, time.sleep, 1.0, 'x', resend=0.05) == 'answer 1'
    assert len(server.futures) == 1


def test_lost_replies_are_sent_again_and_the_rest_cancelled():
    server = Server(lost=2)
    assert call(server.send, time.sleep, 5.0, 'x', resend=0.05) == 'answer 3'
    assert len(server.futures) == 3
    assert [f.cancelled() for f in server.futures] == [True, True, False]


def test_a_late_first_answer_is_taken():
    server = Server(lost=10)

    def advance(dt):
        if len(server.futures) == 2 and not server.futures[0].done():
            server.futures[0].set_result('late answer 1')
        time.sleep(dt)
    assert call(server.send, advance, 5.0, 'x', resend=0.02) == 'late answer 1'
    assert len(server.futures) == 2


def test_never_answered_is_a_timeout_naming_the_call():
    server = Server(lost=1000)
    start = time.monotonic()
    with pytest.raises(TimeoutError, match=r'^no answer from /tank/pause within 0.3 s$'):
        call(server.send, time.sleep, 0.3, '/tank/pause', resend=0.1)
    assert 0.3 <= time.monotonic() - start < 5.0
    assert len(server.futures) >= 2, 'sent again before the timeout'
