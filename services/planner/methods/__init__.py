"""Planning methods behind one interface (`PlanningMethod.choose`)."""
