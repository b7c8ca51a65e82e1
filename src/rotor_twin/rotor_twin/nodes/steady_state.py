"""Steady-state node: the healthy model's periodic response at the commanded speed.

On every ``/rotor/speed_command`` (std_msgs/Float64, transient_local) and on demand
(``~/predict``, std_srvs/Trigger) it solves the steady state for the commanded speed in a
worker thread (executor callbacks never wait for a solve) and publishes
``/rotor/prediction`` (rotor_twin_msgs/SteadyStatePrediction, reliable + transient_local),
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
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from rotor_twin.io.rotor_file import load_model
from rotor_twin.nodes import common, status
from rotor_twin.nodes.messages import prediction_to_msg
from rotor_twin.nodes.prediction import SteadyStatePredictor
from rotor_twin.records import Prediction
from rotor_twin_msgs.msg import SteadyStatePrediction

PARAMETERS = {
    "rotor_file": "two_span.yaml",
    "n_harmonics": 3,
    "model_faults": [""],  # rotor-file faults that belong to the healthy machine (HB)
    "n_modes": -1,  # HB on the Craig–Bampton model with n modes; -1: exact condensation
    "predict_timeout_s": 60.0,
}


class SteadyState(Node):
    """ROS shell over :class:`SteadyStatePredictor`, with one worker thread for solves."""

    def __init__(self, **kwargs) -> None:
        super().__init__("steady_state", **kwargs)
        p = common.declare(self, PARAMETERS)
        self.rotor_path = common.resolve_config(str(p["rotor_file"]), "two_span.yaml")
        status.report(f"loading model {self.rotor_path.name}")
        model = load_model(self.rotor_path)
        n_modes = int(p["n_modes"])
        status.report("preparing the steady-state predictor")
        self.predictor = SteadyStatePredictor(model, n_harmonics=int(p["n_harmonics"]),
                                              faults=[f for f in p["model_faults"] if f],
                                              n_modes=None if n_modes < 0 else n_modes)
        self.timeout_s = float(p["predict_timeout_s"])
        self.hardware_id = f"rotor_twin:{model.name}"

        self.pred_pub = self.create_publisher(SteadyStatePrediction, common.PREDICTION_TOPIC,
                                              common.LATCHED_QOS)
        self.diag_pub = self.create_publisher(common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.EVENTS_QOS)
        self.create_subscription(Float64, common.SPEED_COMMAND_TOPIC, self.on_speed_command,
                                 common.LATCHED_SUB_QOS)
        self.create_service(Trigger, "~/predict", self.on_predict,
                            callback_group=MutuallyExclusiveCallbackGroup())

        self.cv = threading.Condition()
        self.pending: list[tuple[float, float]] = []  # (speed, wall time of the request)
        self.last_speed: float | None = None
        self.done = 0  # predictions published
        self.running = True
        self.worker = threading.Thread(target=self.work, name="steady-state-solver",
                                       daemon=True)
        self.worker.start()

    # ------------------------------------------------------------------ requests
    def on_speed_command(self, msg: Float64) -> None:
        self.request(msg.data)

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
        return prediction_to_msg(pred, self.get_clock().now().to_msg(), self.predictor.model.name)

    def failed_msg(self, speed: float, message: str) -> SteadyStatePrediction:
        """A prediction that says the solve for ``speed`` failed: no harmonics."""
        msg = SteadyStatePrediction()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.predictor.model.name
        msg.speeds_rad_s = common.doubles(self.predictor.model.speeds(speed))
        msg.stable, msg.converged = False, False
        msg.message = message
        return msg

    def publish_diagnostics(self, speed: float, pred: Prediction | None, level: str,
                            message: str, latency_s: float) -> None:
        values = {"speed_rad_s": speed, "latency_s": latency_s,
                  "predictions": self.done + 1, "cache_size": len(self.predictor.cache)}
        if pred is not None:
            values.update(solve_time_s=pred.solve_time_s, cached=pred.cached,
                          stable=pred.stable, converged=pred.converged)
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
