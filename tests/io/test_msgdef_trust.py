"""msgdef.message_class imports only allow-listed (or, for graph types, registered) packages."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from rotor_twin.io import msgdef
from rotor_twin.io.bag_reader import decode
from std_msgs.msg import String


@pytest.fixture
def trap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``trap_msgs`` on sys.path: importing it writes a marker file."""
    marker = tmp_path / "IMPORTED"
    pkg = tmp_path / "lib" / "trap_msgs"
    (pkg / "msg").mkdir(parents=True)
    (pkg / "__init__.py").write_text(
        f"import pathlib\npathlib.Path({str(marker)!r}).write_text('x')\n")
    (pkg / "msg" / "__init__.py").write_text("class Text:\n    pass\n")
    monkeypatch.syspath_prepend(str(pkg.parent))
    yield marker
    for name in [m for m in sys.modules if m.startswith("trap_msgs")]:
        del sys.modules[name]


def test_untrusted_package_is_refused_without_import(trap: Path) -> None:
    for type_name in ("this/msg/Zen", "trap_msgs/msg/Text", "os/msg/Path"):
        with pytest.raises(msgdef.UntrustedTypeError, match="not among the interface packages"):
            msgdef.message_class(type_name)
        with pytest.raises(msgdef.UntrustedTypeError):  # not in the ament index either
            msgdef.message_class(type_name, allow_registered=True)
    assert not trap.exists() and "trap_msgs" not in sys.modules and "this" not in sys.modules
    # decoding such a type goes through the schema text
    msg = decode("trap_msgs/msg/Text", serialize_message(String(data="x")),
                 schema_text="string data\n")
    assert msg.data == "x" and not trap.exists()


def test_trusting_a_package_is_explicit(trap: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(msgdef.TRUSTED_PACKAGES_ENV, "other_msgs, trap_msgs")
    assert "trap_msgs" in msgdef.trusted_packages()
    # trusted, imported, but what it holds is no generated ROS class: refused all the same
    with pytest.raises(msgdef.MessageDefinitionError, match="not a generated ROS interface"):
        msgdef.message_class("trap_msgs/msg/Text")
    assert trap.exists()


def test_standard_and_own_types_resolve() -> None:
    assert msgdef.message_class("std_msgs/msg/String") is String
    from rotor_twin_msgs.msg import ProbeBlock

    assert msgdef.message_class("rotor_twin_msgs/msg/ProbeBlock") is ProbeBlock
    assert msgdef.registered_interface("rotor_twin_msgs/msg/ProbeBlock")
    assert msgdef.registered_interface("std_srvs/srv/Trigger_Request")
    assert not msgdef.registered_interface("std_msgs/msg/NoSuchType")
    with pytest.raises(msgdef.UntrustedTypeError, match="msg/srv/action"):
        msgdef.message_class("std_msgs/evil/String")
