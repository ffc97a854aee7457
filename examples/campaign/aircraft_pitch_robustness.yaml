# Robustness campaign of the pitch attitude hold (config/scenario_aircraft_pitch.yaml):
# does its PID meet the spec (overshoot < 10 %, rise time < 2 s, settling time < 10 s,
# steady-state error < 2 %) on every airframe it may meet?  The airframe matrices and
# the elevator actuator's time constant vary by +-20 %, the attitude sensor's noise seed
# with every run, and the elevator actuator becomes rate limited at a drawn time after
# the pitch command steps.
#
#   campaign examples/campaign/aircraft_pitch_robustness.yaml --out results --plot envelope.png
#   campaign examples/campaign/aircraft_pitch_robustness.yaml --run 17
#
# Schema and output: doc/campaign.md.
scenario: aircraft_pitch
mode: offline
runs: 1000
seed: 1
duration: 15
vary:
  plant.airframe_a: {scale: {uniform: [0.8, 1.2]}}
  plant.airframe_b: {scale: {uniform: [0.8, 1.2]}}
  plant.actuator_time_constant: {uniform: [0.04, 0.06]}
  sensor.seed: {integers: [0, 1000000]}
faults:
  elevator_slow:
    node: plant
    input: elevator_cmd
    fault: rate_limit
    params: {fault_rate: {loguniform: [0.1, 1.0]}}
    start: {uniform: [1.0, 5.0]}
