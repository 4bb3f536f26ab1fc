"""Language: the verb/noun dictionary, the command parser and offline speech recognition. No ROS."""
