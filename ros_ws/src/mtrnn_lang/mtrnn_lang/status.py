"""The /command_status message that the parser and the controller publish."""
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

TOPIC = '/command_status'


def make_status(node_name: str, accepted: bool, message: str, **values) -> DiagnosticStatus:
    """OK (accepted) or ERROR (rejected) status; ``values`` become KeyValue pairs."""
    return DiagnosticStatus(
        level=DiagnosticStatus.OK if accepted else DiagnosticStatus.ERROR,
        name=node_name,
        message=message,
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
    )


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The KeyValue pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}
