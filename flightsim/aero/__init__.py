"""The JSBSim layer: the aircraft's flight dynamics model and its trim (:mod:`.fdm`) and the
flying-qualities checks of the model (:mod:`.flying_qualities`)."""
