"""Running sim episodes and measuring: the navigation benchmark, episode and map evaluation,
and the speed benchmarks of the simulator, SLAM, the log layer and replay. It sits above
``replay`` and ``recorders``: the only package that imports both.
"""
