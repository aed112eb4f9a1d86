"""Model-gap workflow: find where the model and measured data disagree and name the missing effect."""
