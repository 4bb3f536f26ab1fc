"""command_parser node: /command (String) -> /semantic_command [verb, noun] + /command_status."""
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, MultiArrayDimension, String

from icub_sim_bridge.names import Key, Topic
from icub_sim_bridge.names import Node as Names
from icub_sim_bridge.node_main import declare, guarded, spin
from icub_sim_bridge.status import make_status

from ..language import dictionary
from ..language.command_parser import CommandParser


class CommandParserNode(Node):
    """Parses each command; publishes the semantic command or says why not."""

    def __init__(self):
        super().__init__(Names.PARSER)
        name = declare(self, 'dictionary', '9x9', 'dictionary of the commands (9x9 or 3x3, or one your file adds)',
                       read_only=True)
        path = declare(self, 'dictionary_file', '', "'' = the bundled dictionary; or your own YAML", read_only=True)
        # A bad dictionary stops the node at start-up with the loader's message.
        self.parser = CommandParser(dictionary.load(name, path or None))
        self.semantic_pub = self.create_publisher(Float32MultiArray, Topic.SEMANTIC_COMMAND, 10)
        self.status_pub = self.create_publisher(DiagnosticStatus, Topic.COMMAND_STATUS, 10)
        sub = self.create_subscription(String, Topic.COMMAND, guarded(self, self.on_command, self.report_error), 10)
        self.get_logger().info(f'parsing {sub.topic_name} with the {name} dictionary')

    def report_error(self, message: str) -> None:
        self.status_pub.publish(make_status(self.get_name(), False, message))

    def on_command(self, msg: String) -> None:
        result = self.parser.parse(msg.data)
        text = result.text.encode('unicode_escape').decode('ascii')  # printable in logs and values
        # How many nodes (controllers) the semantic command reaches: 0 while a new one is still being discovered.
        listeners = self.semantic_pub.get_subscription_count()
        if not result.accepted:
            self.get_logger().warning(f'rejected {text!r}: {result.message}')
            self.status_pub.publish(make_status(self.get_name(), False, result.message,
                                                **{Key.TEXT: text, Key.LISTENERS: listeners}))
            return
        self.semantic_pub.publish(Float32MultiArray(
            layout=_LAYOUT, data=[result.verb, result.noun]))
        self.status_pub.publish(make_status(
            self.get_name(), True, result.message, **{
                Key.TEXT: text, Key.VERB: f'{result.verb:.1f}', Key.NOUN: f'{result.noun:.1f}',
                Key.VERB_WORD: result.verb_word, Key.NOUN_WORD: result.noun_word, Key.LISTENERS: listeners}))


_LAYOUT = Float32MultiArray().layout
_LAYOUT.dim = [MultiArrayDimension(label='verb_noun', size=2, stride=2)]


def main(args=None):
    spin(CommandParserNode, args)


if __name__ == '__main__':
    main()
