"""pcrl: predictive-coding embeddings that shape sparse rewards (Lu, Tiomkin, Abbeel); the library the stages use.

Importing it first pins the numeric libraries' kernels to one code path on every x86-64 CPU
(:mod:`pcrl.kernels`), before numpy or torch load.
"""

from pcrl import kernels

kernels.pin()
