"""Steady-state node: the healthy model's periodic response at the commanded speed.

On every ``speed_command`` (rotor_twin_msgs/SpeedCommand, transient_local) and on demand
(``~/predict``, std_srvs/Trigger) it solves the steady state for the commanded speed in a
worker thread (executor callbacks never wait for a solve) and publishes
``prediction`` (rotor_twin_msgs/SteadyStatePrediction, reliable + transient_local),
one per command, in command order, stamped with the simulated time of publication. A
solve that fails is published too, as a prediction with no harmonics (``converged``
false, the error as ``message``), so a consumer waiting for that speed's prediction
knows it will not come. Results are cached per speed. ``/diagnostics`` carries
"steady_state: prediction" with the latency from the command's arrival to the published
prediction.
"""

from __future__ import annotations

import threading
import time

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from rotor_twin.io.rotor_file import load_model
from rotor_twin.nodes import common, status
from rotor_twin.nodes.messages import prediction_to_msg
from rotor_twin.nodes.prediction import SteadyStatePredictor
from rotor_twin.records import Prediction
from rotor_twin_msgs.msg import SpeedCommand, SteadyStatePrediction

P = common.Param
PARAMETERS = {
    "rotor_file": P("two_span.yaml", "rotor YAML file (as given, else in config/)",
                    why="the model is assembled at start-up: restart the node"),
    "n_harmonics": P(3, "harmonics kept in the prediction (0..n)", range=(1, 64),
                     why="cached predictions were solved with it: restart the node"),
    "model_faults": P(Parameter.Type.STRING_ARRAY, "rotor-file faults that belong to the "
                      "healthy machine (solved by harmonic balance); unset: none (linear)",
                      why="the healthy model is fixed at start-up: restart the node"),
    "n_modes": P(Parameter.Type.INTEGER, "harmonic balance on the Craig-Bampton model with "
                 "this many modes; unset: exact condensation", range=(1, 10_000),
                 why="the reduced model is built at start-up: restart the node"),
    "predict_timeout_s": P(60.0, "longest wait of a ~/predict call for its prediction",
                           "s", (0.0, 1e6), live=True),
}


class SteadyState(Node):
    """ROS shell over :class:`SteadyStatePredictor`, with one worker thread for solves."""

    def __init__(self, **kwargs) -> None:
        super().__init__("steady_state", **kwargs)
        p = common.declare(self, PARAMETERS, self.apply_parameter)
        self.rotor_path = common.resolve_config(str(p["rotor_file"]), "two_span.yaml")
        status.report(f"loading model {self.rotor_path.name}")
        model = load_model(self.rotor_path)
        n_modes = p["n_modes"]
        status.report("preparing the steady-state predictor")
        self.predictor = SteadyStatePredictor(model, n_harmonics=int(p["n_harmonics"]),
                                              faults=[f for f in p["model_faults"] or [] if f],
                                              n_modes=None if n_modes is None else int(n_modes))
        self.timeout_s = float(p["predict_timeout_s"])
        self.machine = common.machine_name(self, model.name)
        self.hardware_id = self.machine

        self.pred_pub = self.create_publisher(SteadyStatePrediction, common.PREDICTION_TOPIC,
                                              common.LATCHED_QOS)
        self.diag_pub = self.create_publisher(common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.EVENTS_QOS)
        self.create_subscription(SpeedCommand, common.SPEED_COMMAND_TOPIC, self.on_speed_command,
                                 common.LATCHED_SUB_QOS)
        self.create_service(Trigger, "~/predict", self.on_predict,
                            qos_profile=common.SERVICES_QOS,
                            callback_group=MutuallyExclusiveCallbackGroup())

        self.cv = threading.Condition()
        self.pending: list[tuple[float, float]] = []  # (speed, wall time of the request)
        self.last_speed: float | None = None
        self.done = 0  # predictions published
        self.running = True
        self.worker = threading.Thread(target=self.work, name="steady-state-solver",
                                       daemon=True)
        self.worker.start()

    def apply_parameter(self, name: str, value) -> str:
        """Apply a live parameter change ('' = applied)."""
        if name == "predict_timeout_s":
            self.timeout_s = float(value)
        return ""

    # ------------------------------------------------------------------ requests
    def on_speed_command(self, msg: SpeedCommand) -> None:
        self.request(msg.target_rad_s)

    def request(self, speed: float) -> int:
        """Queue a solve; the count the result will reach. Every commanded speed gets its
        prediction, in order (a consumer lagging behind in fast mode still needs the one
        for the speed its data is at); a speed already queued is not queued twice."""
        with self.cv:
            self.last_speed = speed
            if all(abs(s - speed) > 1e-6 for s, _ in self.pending):
                self.pending.append((speed, time.monotonic()))
            self.cv.notify_all()
            return self.done + len(self.pending)

    def on_predict(self, request: Trigger.Request, response: Trigger.Response):
        if self.last_speed is None:
            response.success, response.message = False, "no speed command received yet"
            return response
        speed = self.last_speed
        target = self.request(speed)
        with self.cv:
            ok = self.cv.wait_for(lambda: self.done >= target or not self.running,
                                  timeout=self.timeout_s)
        response.success = bool(ok and self.running)
        response.message = (f"prediction for {speed:g} rad/s published" if response.success
                            else f"no prediction for {speed:g} rad/s within {self.timeout_s:g} s")
        return response

    # ------------------------------------------------------------------ worker
    def work(self) -> None:
        while True:
            with self.cv:
                self.cv.wait_for(lambda: bool(self.pending) or not self.running)
                if not self.running:
                    return
                speed, t_request = self.pending.pop(0)
            status.report(f"predicting the steady state at {speed:g} rad/s")
            try:
                pred = self.predictor.predict(speed)
                level, message = ("OK" if pred.converged else "WARN"), pred.message
            except Exception as exc:  # a failed solve is reported, never fatal
                pred, level = None, "ERROR"
                message = f"steady state at {speed:g} rad/s failed: {type(exc).__name__}: {exc}"
                self.get_logger().error(message)
            with self.cv:
                if not self.running:  # stopping: the node's publishers are going away
                    return
                self.pred_pub.publish(self.to_msg(pred) if pred is not None
                                      else self.failed_msg(speed, message))
                latency = time.monotonic() - t_request
                self.publish_diagnostics(speed, pred, level, message, latency)
                self.done += 1
                self.cv.notify_all()
                if not self.pending:
                    status.report("ready", busy=False)

    def to_msg(self, pred: Prediction) -> SteadyStatePrediction:
        return prediction_to_msg(pred, self.get_clock().now().to_msg(), self.machine)

    def failed_msg(self, speed: float, message: str) -> SteadyStatePrediction:
        """A prediction that says the solve for ``speed`` failed: no harmonics."""
        msg = SteadyStatePrediction(machine=self.machine)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.speeds_rad_s = common.doubles(self.predictor.model.speeds(speed))
        msg.stability = SteadyStatePrediction.STABILITY_UNKNOWN
        msg.converged = False
        msg.message = message
        return msg

    def publish_diagnostics(self, speed: float, pred: Prediction | None, level: str,
                            message: str, latency_s: float) -> None:
        values = {"speed_rad_s": speed, "latency_s": latency_s,
                  "predictions": self.done + 1, "cache_size": len(self.predictor.cache)}
        if pred is not None:
            values.update(solve_time_s=pred.solve_time_s, cached=pred.cached,
                          stable="unknown" if pred.stable is None else pred.stable,
                          converged=pred.converged)
        status = common.diagnostic_status("steady_state: prediction", level, message, values,
                                          self.hardware_id)
        self.diag_pub.publish(common.diagnostic_array(self, [status]))

    def close(self) -> None:
        with self.cv:
            self.running = False
            self.cv.notify_all()
        self.worker.join(timeout=5.0)


def main(args: list[str] | None = None) -> int:
    return common.run_node(SteadyState, args, threads=2, name="steady_state")


if __name__ == "__main__":
    raise SystemExit(main())
