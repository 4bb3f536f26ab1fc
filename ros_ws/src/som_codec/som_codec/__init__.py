"""som_codec: Self-Organizing Maps that turn values into sparse codes and back."""
