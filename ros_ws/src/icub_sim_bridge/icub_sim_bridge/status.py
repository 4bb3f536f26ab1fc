"""The /command_status message (diagnostic_msgs/DiagnosticStatus) of the parser, the controller and the bridge."""
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue


def make_status(node_name: str, accepted: bool, message: str, **values) -> DiagnosticStatus:
    """OK (accepted) or ERROR (rejected) status; ``values`` (names.Key) become KeyValue pairs."""
    return make_level_status(node_name, DiagnosticStatus.OK if accepted else DiagnosticStatus.ERROR, message,
                             **values)


def make_level_status(node_name: str, level: bytes, message: str, **values) -> DiagnosticStatus:
    """A status of any level (the bridge's verdict is OK or WARN)."""
    return DiagnosticStatus(level=level, name=node_name, message=message,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The KeyValue pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}
