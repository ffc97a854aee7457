"""
A separate process that calls the clock's standard simulation services and action.

Reads one JSON request per line on stdin and answers each with one JSON line:

- ``{"op": "call", "srv": "StepSimulation", "req": {"steps": 5}}``: calls
  ``/clock/step_simulation`` (the name from the type), answers ``{"response": {...}}``;
- ``{"op": "goal", "steps": 20, "cancel_after": 3}``: sends a SimulateSteps goal
  (cancelled after that many feedback messages, if given, once the service
  call ``"during"`` made then is answered), answers
  ``{"status": N, "result": {...}, "feedback": [[completed, remaining], ...]}``.

Every client is made and discovered at start, then ``{"ready": true}`` is printed.
"""

import json
import re
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosidl_runtime_py import message_to_ordereddict, set_message_fields
from simulation_interfaces import srv
from simulation_interfaces.action import SimulateSteps

SERVICES = ('GetSimulatorFeatures', 'GetSimulationState', 'SetSimulationState', 'StepSimulation',
            'ResetSimulation', 'GetEntities', 'GetEntityInfo')


def snake(name):
    """Return a CamelCase type name as the service's snake_case name."""
    return re.sub(r'(?<!^)(?=[A-Z])', '_', name).lower()


def spin_until(executor, condition, timeout=60.0):
    """Spin until ``condition()``; raise TimeoutError after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError('timed out')
        executor.spin_once(timeout_sec=0.01)


def call(executor, clients, ask):
    """Call the service ``ask['srv']`` with ``ask['req']``; return the response as a dict."""
    request = getattr(srv, ask['srv']).Request()
    set_message_fields(request, ask.get('req', {}))
    future = clients[ask['srv']].call_async(request)
    spin_until(executor, future.done)
    return message_to_ordereddict(future.result())


def main():
    """Serve the requests on stdin."""
    rclpy.init()
    node = Node('sim_api_client')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    clients = {name: node.create_client(getattr(srv, name), f'/clock/{snake(name)}')
               for name in SERVICES}
    action = ActionClient(node, SimulateSteps, '/clock/simulate_steps')
    by_goal = {}

    def on_feedback(msg):
        by_goal.setdefault(bytes(msg.goal_id.uuid), []).append(
            [msg.feedback.completed_steps, msg.feedback.remaining_steps])
    node.create_subscription(SimulateSteps.Impl.FeedbackMessage,
                             '/clock/simulate_steps/_action/feedback', on_feedback,
                             QoSProfile(depth=1000))
    spin_until(executor, lambda: all(c.service_is_ready() for c in clients.values())
               and action.server_is_ready())
    # A reply can be lost while the server has not matched this client's reply reader.
    end = time.monotonic() + 1.0
    spin_until(executor, lambda: time.monotonic() > end)
    print(json.dumps({'ready': True}), flush=True)
    for line in sys.stdin:
        ask = json.loads(line)
        if ask['op'] == 'call':
            answer = {'response': call(executor, clients, ask)}
        else:
            # The feedback as published, from the topic: rclpy's ActionClient drops the
            # feedback that it takes after the goal's result.
            sent = action.send_goal_async(SimulateSteps.Goal(steps=ask['steps']))
            spin_until(executor, sent.done)
            handle = sent.result()
            feedback = by_goal.setdefault(bytes(handle.goal_id.uuid), [])
            result = handle.get_result_async()
            cancel = ask.get('cancel_after')
            answer = {}
            if cancel is not None:
                spin_until(executor, lambda: len(feedback) >= cancel or result.done())
                during = ask.get('during')
                if during is not None:
                    answer['during'] = call(executor, clients, during)
                handle.cancel_goal_async()
            spin_until(executor, result.done)
            # The feedback is another topic than the result: the last may come after it.
            quiet = [time.monotonic(), len(feedback)]

            def settled():
                if len(feedback) != quiet[1]:
                    quiet[:] = [time.monotonic(), len(feedback)]
                return time.monotonic() - quiet[0] > 0.5
            spin_until(executor, settled)
            answer.update(status=result.result().status,
                          result=message_to_ordereddict(result.result().result),
                          feedback=feedback)
        print(json.dumps(answer), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
