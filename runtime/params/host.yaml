# What the services ask of the computer they run on (runtime/cpu_wake.py), held while each runs.
# Linux PM QoS, /dev/cpu_dma_latency: the longest wake-up (us) the CPUs' idle states may cost. 0 keeps them
# polling instead of halting, as rt-tests' cyclictest asks by default and real-time tuning guides advise:
# a halted (virtual) CPU wakes with its caches cold, and the first work after a LiDAR period costs several
# times its warm figure (here, a scan's decode after a 25 ms sleep: 315 us halting, 59 us held at 0).
# null leaves the idle states to the kernel: a battery's choice, for a few watts and that latency.
cpu_wake_latency_us: 0
