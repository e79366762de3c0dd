"""The generated scenario: configuration, IDs, the network and demand, the test corridors."""
