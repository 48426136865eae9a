"""drivers: what runs on the printer: serial G-code client, Z stage, projector outputs and the job runner."""
