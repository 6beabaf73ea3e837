# No injected faults.
name: none
