"""Model-gap workflow (issue 5): find where the model and measured data disagree and name the missing effect."""
