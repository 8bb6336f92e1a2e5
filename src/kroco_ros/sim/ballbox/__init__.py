"""The ball-in-box task of the force policy (the second paper): the box on the hand, the
scripted teacher, and the evaluation of learned policies against it."""
