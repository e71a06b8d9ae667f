# a slow tick without a link.can section: the CANopen defaults must still validate
tick: {period_s: 0.05, input_timeout_s: 0.2, feedback_timeout_s: 0.2}
