"""The study server (see the study-server issue); empty until it lands."""
