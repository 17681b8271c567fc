"""The models in plain Python, FMI-neutral: the kind machinery and parameter declarations, the
arm's dynamics and observers, and one module per component (plant, trajectory, the four
controllers, encoder, actuator) holding its parameters, its model and its kind; the registry of
kinds."""
