"""The shared whole-body controller: masked directives in, joint PD targets out."""
