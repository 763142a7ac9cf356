"""``pbd bench rank``: how long a ranker takes to rank a grasp set."""
