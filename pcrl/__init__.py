"""pcrl: predictive-coding embeddings that shape sparse rewards (Lu, Tiomkin, Abbeel); the library the stages use."""
